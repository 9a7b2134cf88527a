//! The pictures of the ribbon (`ribbon_actuator::picture`, `ribbon-sim ... --pictures`,
//! `--animation`): the strip is drawn where the state is (the arch at rest, the arch inside
//! out at 180 deg), its shading changes exactly where `Omega2` changes sign, and a picture
//! of every kind renders (resvg).

mod common;

use nalgebra::Vector3;
use ribbon_actuator::config::SimConfig;
use ribbon_actuator::picture::{self, FACE_IN, FACE_OUT, Frame, Layout, View};
use ribbon_actuator::rod::frames::Kinematics;
use ribbon_actuator::rod::{RodModel, RodState};
use ribbon_actuator::solver::Solver;
use ribbon_actuator::solver::sweep::{SweepOptions, sweep_with_states};

/// The value of the attribute `name` in the tag `tag`.
fn attr<'a>(tag: &'a str, name: &str) -> Option<&'a str> {
    let start = tag.find(&format!(" {name}=\""))? + name.len() + 3;
    let len = tag[start..].find('"')?;
    Some(&tag[start..start + len])
}

/// A panel of a picture: its view, its projection, and its pieces (vertex, corners in
/// pixels, fill).
struct Panel {
    view: String,
    origin: [f64; 2],
    scale: f64,
    pieces: Vec<(usize, Vec<[f64; 2]>, String)>,
}

/// The panels of an SVG picture, as its attributes describe them.
fn panels(svg: &str) -> Vec<Panel> {
    svg.split("<g class=\"panel\"")
        .skip(1)
        .map(|chunk| {
            let head = &chunk[..chunk.find('>').unwrap()];
            let num = |n: &str| attr(head, n).unwrap().parse::<f64>().unwrap();
            let body = &chunk[..chunk.find("</g>").unwrap()];
            let pieces = body
                .split("<polygon")
                .skip(1)
                .map(|p| {
                    let tag = &p[..p.find("/>").unwrap()];
                    let corners = attr(tag, "points")
                        .unwrap()
                        .split(' ')
                        .map(|xy| {
                            let (x, y) = xy.split_once(',').unwrap();
                            [x.parse().unwrap(), y.parse().unwrap()]
                        })
                        .collect();
                    (
                        attr(tag, "data-v").unwrap().parse().unwrap(),
                        corners,
                        attr(tag, "fill").unwrap().to_string(),
                    )
                })
                .collect();
            Panel {
                view: attr(&format!(" {head}"), "data-view").unwrap().to_string(),
                origin: [num("data-origin-x"), num("data-origin-y")],
                scale: num("data-scale"),
                pieces,
            }
        })
        .collect()
}

/// The pixel where `panel` must put the lab point `p`: the front view is (x, z), the top
/// view (x, y), each scaled and placed by the panel's own attributes (pixels grow down).
fn expected_pixel(panel: &Panel, p: Vector3<f64>) -> [f64; 2] {
    let (right, up) = match panel.view.as_str() {
        "front" => (p.x, p.z),
        "top" => (p.x, p.y),
        other => panic!("no check for the view {other}"),
    };
    [
        panel.origin[0] + panel.scale * right,
        panel.origin[1] - panel.scale * up,
    ]
}

/// The corners of vertex `v`'s piece in the lab, as the picture module documents them: the
/// cross-sections at the middles of its edges and the vertex itself, each +- w/2 along the
/// width direction `d2` (per edge; the mean of the two at the vertex).
fn corners(state: &RodState, kin: &Kinematics, w: f64, v: usize) -> [Vector3<f64>; 6] {
    let h = 0.5 * w;
    let mid = |j: usize| 0.5 * (state.node(j) + state.node(j + 1));
    let (a, b) = (kin.d2[v - 1].normalize(), kin.d2[v].normalize());
    let m = (a + b).normalize();
    let x = state.node(v);
    [
        mid(v - 1) + h * a,
        x + h * m,
        mid(v) + h * b,
        mid(v) - h * b,
        x - h * m,
        mid(v - 1) - h * a,
    ]
}

fn kinematics(model: &RodModel, state: &RodState) -> Kinematics {
    let mut kin = Kinematics::default();
    kin.compute(model, state, &state.q);
    kin
}

/// `Omega2` at vertex `v`, its sign only, from the frames alone: the curvature binormal
/// `kb` along the vertex's mean width direction.
fn omega2_sign(kin: &Kinematics, v: usize) -> bool {
    kin.kb[v - 1].dot(&(kin.d2[v - 1] + kin.d2[v])) < 0.0
}

/// Checks every piece of every front and top panel of `svg` against `state`; returns the
/// largest distance found (px).
fn check_placement(svg: &str, model: &RodModel, state: &RodState) -> f64 {
    let kin = kinematics(model, state);
    let mut worst: f64 = 0.0;
    let all = panels(svg);
    assert!(all.iter().any(|p| p.view == "front") && all.iter().any(|p| p.view == "top"));
    for panel in all.iter().filter(|p| p.view != "oblique") {
        assert_eq!(panel.pieces.len(), model.segments, "one piece per vertex");
        for (v, drawn, _) in &panel.pieces {
            for (c, p) in drawn.iter().zip(corners(state, &kin, model.ribbon.width, *v)) {
                let e = expected_pixel(panel, p);
                worst = worst.max((c[0] - e[0]).hypot(c[1] - e[1]));
            }
        }
    }
    worst
}

fn frame(solver: &mut Solver, state: &RodState, label: &str) -> Frame {
    Frame {
        label: label.into(),
        strip: solver.strip(&mut state.clone()),
    }
}

/// The default ribbon's states along the paper's sweep at `at_deg` (the nearest samples).
fn sweep_states(cfg: &SimConfig, at_deg: &[f64]) -> Vec<(f64, RodState)> {
    let mut solver = common::solver(cfg);
    let mut got: Vec<Option<(f64, RodState)>> = vec![None; at_deg.len()];
    sweep_with_states(&mut solver, SweepOptions::default(), |s, state| {
        let deg = s.phi.to_degrees();
        for (slot, a) in got.iter_mut().zip(at_deg) {
            if slot.as_ref().is_none_or(|(d, _)| (deg - a).abs() < (d - a).abs()) {
                *slot = Some((deg, state.clone()));
            }
        }
    })
    .unwrap();
    got.into_iter().flatten().collect()
}

#[test]
fn the_arch_at_rest_is_drawn_where_it_is() {
    // The base state: the semicircle of radius R in the x-z plane, d2 = +y. Coordinates are
    // written to 0.1 px, so each corner is within 0.05 px of its projection (0.08 px allowed
    // for the rounding of the panel's origin and scale, written to 1e-4 px and 1e-6 px/m).
    let cfg = SimConfig::default();
    let model = RodModel::new(&cfg).unwrap();
    let mut solver = common::solver(&cfg);
    let state = model.base_state();
    // The state itself is the arch: nodes within 5e-4 R of the circle (the polygon's
    // corners lie on a circle of R / cos(pi / 2N)), y = 0.
    let r = model.ribbon.arch_radius;
    for k in 1..=model.segments {
        let p = state.node(k);
        assert!((p.x.hypot(p.z) - r).abs() < 5e-4 * r && p.y.abs() < 1e-12 && p.z > 0.0);
    }
    let f = frame(&mut solver, &state, "rest");
    let svg = picture::picture(&[f], &[View::Front, View::Top], Layout::Panels, "rest");
    let worst = check_placement(&svg, &model, &state);
    assert!(worst < 0.08, "a corner {worst} px from where the state puts it");
    // Seen from above the strip spans y = -w/2 .. w/2: w times the scale in pixels.
    let top = panels(&svg).into_iter().find(|p| p.view == "top").unwrap();
    let (lo, hi) = top
        .pieces
        .iter()
        .flat_map(|(_, c, _)| c.iter().map(|p| p[1]))
        .fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), y| (a.min(y), b.max(y)));
    assert!(((hi - lo) - model.ribbon.width * top.scale).abs() < 0.1);
    // Every piece shows the base arch's outer face.
    assert!(top.pieces.iter().all(|(_, _, fill)| fill == FACE_OUT));
}

#[test]
fn the_arch_inside_out_at_180_deg_is_drawn_where_it_is_and_shaded_so() {
    // After the flip, at 180 deg, the ribbon is the base arch turned inside out (the
    // half-turn symmetry): the centerline a semicircle again, d2 = -y, Omega2 < 0 everywhere.
    let cfg = SimConfig::default();
    let model = RodModel::new(&cfg).unwrap();
    let (deg, state) = sweep_states(&cfg, &[180.0]).pop().unwrap();
    assert!((deg - 180.0).abs() < 1e-9);
    let kin = kinematics(&model, &state);
    let r = model.ribbon.arch_radius;
    // The equilibrium at 180 deg against the base arch: 2e-3 R covers the inextensibility
    // penalty's strain and the ends' clamped twist (measured 1e-4 R .. 1e-3 R).
    for k in 1..=model.segments {
        let p = state.node(k);
        assert!(
            (p.x.hypot(p.z) - r).abs() < 2e-3 * r && p.y.abs() < 2e-3 * r,
            "node {k}: {p}"
        );
    }
    assert!(
        (1..=model.segments).all(|v| omega2_sign(&kin, v)),
        "inside out everywhere"
    );
    let mut solver = common::solver(&cfg);
    let f = frame(&mut solver, &state, "180 deg");
    let svg = picture::picture(&[f], &[View::Front, View::Top], Layout::Panels, "180");
    let worst = check_placement(&svg, &model, &state);
    assert!(worst < 0.08, "a corner {worst} px from where the state puts it");
    for p in panels(&svg) {
        assert!(p.pieces.iter().all(|(_, _, fill)| fill == FACE_IN), "{} view", p.view);
    }
}

#[test]
fn the_shading_changes_exactly_where_omega2_changes_sign() {
    // At 110 deg, before the flip, the twist gathered near the clamps has turned the ends
    // past 90 deg (Omega2 < 0 there) while the middle is upright (Omega2 > 0): a state with
    // sign changes along the arch. Each piece's fill must be its vertex's sign, from the
    // frames alone; so the fill changes between two neighbours exactly where the sign does.
    let cfg = SimConfig::default();
    let model = RodModel::new(&cfg).unwrap();
    let mut solver = common::solver(&cfg);
    let states = sweep_states(&cfg, &[60.0, 110.0]);
    let mut changes = 0;
    for (deg, state) in &states {
        let kin = kinematics(&model, state);
        let f = frame(&mut solver, state, "");
        let svg = picture::picture(&[f], &[View::Front, View::Top, View::Oblique], Layout::Overlay, "");
        for panel in panels(&svg) {
            let mut fills = vec![String::new(); model.segments + 1];
            for (v, _, fill) in &panel.pieces {
                let want = if omega2_sign(&kin, *v) { FACE_IN } else { FACE_OUT };
                assert_eq!(fill, want, "{deg} deg, {} view, vertex {v}", panel.view);
                fills[*v] = fill.clone();
            }
            for v in 1..model.segments {
                let sign_changes = omega2_sign(&kin, v) != omega2_sign(&kin, v + 1);
                assert_eq!(fills[v] != fills[v + 1], sign_changes, "{deg} deg, vertex {v}");
                changes += usize::from(sign_changes);
            }
        }
    }
    // The check met sign changes (at 110 deg, near each clamp, in each of the three views).
    assert!(changes >= 6, "{changes} sign changes");
}

/// Renders the SVG file `path` with resvg; the number of pixels of each face colour.
fn render(path: &std::path::Path) -> (usize, usize) {
    let data = std::fs::read(path).unwrap();
    let tree = resvg::usvg::Tree::from_data(&data, &resvg::usvg::Options::default())
        .unwrap_or_else(|e| panic!("{}: {e}", path.display()));
    let size = tree.size().to_int_size();
    let mut pixmap = resvg::tiny_skia::Pixmap::new(size.width(), size.height()).unwrap();
    resvg::render(&tree, resvg::tiny_skia::Transform::default(), &mut pixmap.as_mut());
    let colour = |hex: &str| {
        let n = u32::from_str_radix(&hex[1..], 16).unwrap();
        [(n >> 16) as u8, (n >> 8) as u8, n as u8]
    };
    let (out, inside) = (colour(FACE_OUT), colour(FACE_IN));
    let near = |p: &[u8], c: [u8; 3]| p.iter().zip(c).all(|(a, b)| a.abs_diff(b) <= 2);
    pixmap.data().chunks(4).fold((0, 0), |(a, b), p| {
        (a + usize::from(near(p, out)), b + usize::from(near(p, inside)))
    })
}

fn ribbon_sim(args: &[&str]) {
    let out = std::process::Command::new(env!("CARGO_BIN_EXE_ribbon-sim"))
        .args(args)
        .output()
        .unwrap();
    assert!(
        out.status.success(),
        "{args:?}: {}",
        String::from_utf8_lossy(&out.stderr)
    );
}

#[test]
fn a_picture_of_every_kind_renders() {
    // Through the command line, as a user makes them: a sweep's panels and its stroboscopic
    // overlay in all three views, a run's pictures (frames through the snap, and --every),
    // and the animation. Each renders with resvg, and shows both faces (every one of these
    // goes from the base arch to inside out).
    let dir = std::env::temp_dir().join(format!("ribbon-pictures-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let file = |name: &str| dir.join(name).to_str().unwrap().to_string();
    let config = concat!(env!("CARGO_MANIFEST_DIR"), "/config/default.yaml");
    ribbon_sim(&["sweep", "--config", config, "--pictures", &file("sweep.svg")]);
    ribbon_sim(&[
        "sweep",
        "--pictures",
        &file("overlay.svg"),
        "--layout",
        "overlay",
        "--views",
        "front,top,oblique",
        "--at-deg",
        "0,60,110,115,116,150,180",
    ]);
    let run = ["run", "--to-deg", "150", "--rate", "90"];
    ribbon_sim(&[&run[..], &["--pictures", &file("run.svg"), "--frames", "6"]].concat());
    ribbon_sim(
        &[
            &run[..],
            &[
                "--pictures",
                &file("every.svg"),
                "--every",
                "0.5",
                "--layout",
                "overlay",
            ],
        ]
        .concat(),
    );
    ribbon_sim(
        &[
            &run[..],
            &["--animation", &file("animation.svg"), "--animation-frames", "12"],
        ]
        .concat(),
    );
    for name in ["sweep.svg", "overlay.svg", "run.svg", "every.svg"] {
        let (out, inside) = render(&dir.join(name));
        assert!(
            out > 100 && inside > 100,
            "{name}: {out} and {inside} pixels of the two faces"
        );
    }
    // The animation's first frame (all that shows without SMIL) is the snap's onset.
    let (out, _) = render(&dir.join("animation.svg"));
    assert!(out > 100, "animation: {out} pixels");
    let svg = std::fs::read_to_string(dir.join("animation.svg")).unwrap();
    assert_eq!(svg.matches("<g class=\"frame\"").count(), 12);
    assert_eq!(svg.matches("<animate ").count(), 12);
    let _ = std::fs::remove_dir_all(&dir);
}
