//! Renders SVG files to PNG with resvg (the renderer the picture tests use), to look at a
//! picture where no SVG viewer is installed: `cargo run --release --example svg_to_png --
//! IN.svg OUT.png [IN.svg OUT.png ...]`. Text is not drawn (resvg is built without fonts).

fn main() {
    let args: Vec<String> = std::env::args().skip(1).collect();
    assert!(
        !args.is_empty() && args.len() % 2 == 0,
        "usage: svg_to_png IN.svg OUT.png [IN.svg OUT.png ...]"
    );
    for pair in args.chunks(2) {
        let data = std::fs::read(&pair[0]).unwrap_or_else(|e| panic!("{}: {e}", pair[0]));
        let tree = resvg::usvg::Tree::from_data(&data, &resvg::usvg::Options::default())
            .unwrap_or_else(|e| panic!("{}: {e}", pair[0]));
        let size = tree.size().to_int_size();
        let mut pixmap = resvg::tiny_skia::Pixmap::new(size.width(), size.height()).expect("a size");
        resvg::render(&tree, resvg::tiny_skia::Transform::default(), &mut pixmap.as_mut());
        pixmap.save_png(&pair[1]).unwrap_or_else(|e| panic!("{}: {e}", pair[1]));
        println!("{} -> {} ({} x {})", pair[0], pair[1], size.width(), size.height());
    }
}
