//! Pictures of the ribbon itself (SVG): the strip of width `w` along `d2`, seen from the
//! front (the x-z plane), from above (x-y) or obliquely, shaded by which face is on the
//! outside of the bend (the sign of `Omega2`), so that the inside-out state shows. Plain
//! functions of [`Strip`]s: projection, the polygons of a view, panels of frames
//! (stroboscopic overlays like the paper's Fig. 4b and 4d, or a grid of small panels) and a
//! SMIL-animated SVG of frames, all from the same drawing code.
//!
//! Each piece of the strip (one per vertex, [`Strip`]) is a hexagon through the vertex and
//! the two cross-sections that bound it, drawn far to near (the painter's order), filled
//! with [`FACE_OUT`] where `Omega2 >= 0` (the face that is outside in the base arch) and
//! [`FACE_IN`] where it is negative (inside out), with a darker outline so that a strip seen
//! edge-on (the base arch from the front) still shows as its centerline. Every panel's group
//! carries its projection (`data-origin-x`, `data-origin-y`: the pixel of the lab origin;
//! `data-scale`: pixels per metre; `data-view`), every piece its vertex (`data-v`), so the
//! picture can be checked against the state it shows.

use crate::Real;
use crate::observe::Strip;
use nalgebra::Vector3;
use std::fmt::Write as _;

/// The fill of a piece whose face outside the bend is the base arch's (`Omega2 >= 0`).
pub const FACE_OUT: &str = "#e8913a";
/// The fill of a piece turned inside out (`Omega2 < 0`).
pub const FACE_IN: &str = "#3a78c2";
const EDGE_OUT: &str = "#8a4a10";
const EDGE_IN: &str = "#163e70";

/// A direction to look at the ribbon from (orthographic).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum View {
    /// From the front: x to the right, z up (the x-z plane; the viewer on the -y side).
    Front,
    /// From above: x to the right, y up (the x-y plane; the viewer on the +z side).
    Top,
    /// From the front, 30 deg above and 25 deg to the left.
    Oblique,
}

impl View {
    /// The view's name, as `--views` takes it.
    pub fn name(self) -> &'static str {
        match self {
            View::Front => "front",
            View::Top => "top",
            View::Oblique => "oblique",
        }
    }

    /// The view of a name (`front`, `top`, `oblique`).
    pub fn parse(name: &str) -> Option<View> {
        [View::Front, View::Top, View::Oblique]
            .into_iter()
            .find(|v| v.name() == name.trim())
    }

    /// The screen's right and up directions and the direction toward the viewer (lab frame,
    /// orthonormal).
    pub fn basis(self) -> [Vector3<Real>; 3] {
        match self {
            View::Front => [Vector3::x(), Vector3::z(), -Vector3::y()],
            View::Top => [Vector3::x(), Vector3::y(), Vector3::z()],
            View::Oblique => {
                let (el, az) = (30f64.to_radians(), (-25f64).to_radians());
                let front = [
                    Vector3::x(),
                    Vector3::new(0.0, el.sin(), el.cos()),
                    Vector3::new(0.0, -el.cos(), el.sin()),
                ];
                let rz = nalgebra::Rotation3::from_axis_angle(&Vector3::z_axis(), az);
                front.map(|v| rz * v)
            }
        }
    }

    /// A lab point's screen coordinates (right, up) and its depth toward the viewer (m).
    pub fn project(self, p: &Vector3<Real>) -> [Real; 3] {
        let [r, u, e] = self.basis();
        [r.dot(p), u.dot(p), e.dot(p)]
    }
}

/// One frame: a strip and its label (a stage angle, a time).
#[derive(Debug, Clone)]
pub struct Frame {
    pub label: String,
    pub strip: Strip,
}

/// The pieces of `strip` seen in `view`: each the vertex it belongs to, its depth, its
/// hexagon's corners on screen (m) and whether it is inside out; far to near.
pub fn pieces(strip: &Strip, view: View) -> Vec<(usize, Real, [[Real; 2]; 6], bool)> {
    let h = 0.5 * strip.width;
    let mut out: Vec<_> = strip
        .vertices
        .iter()
        .enumerate()
        .map(|(k, (x, d2, omega2))| {
            let (a, b) = (&strip.sections[k], &strip.sections[k + 1]);
            let corners = [
                a.0 + h * a.1,
                x + h * d2,
                b.0 + h * b.1,
                b.0 - h * b.1,
                x - h * d2,
                a.0 - h * a.1,
            ]
            .map(|p| {
                let [r, u, _] = view.project(&p);
                [r, u]
            });
            (k + 1, view.project(x)[2], corners, *omega2 < 0.0)
        })
        .collect();
    out.sort_by(|a, b| a.1.total_cmp(&b.1));
    out
}

/// Where a panel puts the lab frame: the pixel of the origin and pixels per metre.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Placement {
    pub origin: [Real; 2],
    pub scale: Real,
}

impl Placement {
    /// The pixel of screen coordinates (right, up; m).
    pub fn pixel(&self, p: [Real; 2]) -> [Real; 2] {
        [self.origin[0] + self.scale * p[0], self.origin[1] - self.scale * p[1]]
    }

    /// The placement that fits every frame's strip, seen in `view`, in a box of `size`
    /// pixels at `corner` (top left), with a margin of 8 % and the label's band on top.
    pub fn fit(frames: &[&Strip], view: View, corner: [Real; 2], size: [Real; 2]) -> Placement {
        let (mut lo, mut hi) = ([Real::INFINITY; 2], [Real::NEG_INFINITY; 2]);
        for s in frames {
            let h = 0.5 * s.width;
            let points = s
                .sections
                .iter()
                .flat_map(|(c, d2)| [c + h * d2, c - h * d2])
                .chain(s.vertices.iter().flat_map(|(x, d2, _)| [x + h * d2, x - h * d2]));
            for p in points {
                let [r, u, _] = view.project(&p);
                lo = [lo[0].min(r), lo[1].min(u)];
                hi = [hi[0].max(r), hi[1].max(u)];
            }
        }
        if !lo[0].is_finite() {
            (lo, hi) = ([-1.0, -1.0], [1.0, 1.0]);
        }
        let band = 18.0;
        let (w, h) = (size[0] * 0.84, (size[1] - band) * 0.84);
        let span = [(hi[0] - lo[0]).max(1e-9), (hi[1] - lo[1]).max(1e-9)];
        let scale = (w / span[0]).min(h / span[1]);
        let centre = [0.5 * (lo[0] + hi[0]), 0.5 * (lo[1] + hi[1])];
        let mid = [corner[0] + 0.5 * size[0], corner[1] + band + 0.5 * (size[1] - band)];
        Placement {
            origin: [mid[0] - scale * centre[0], mid[1] + scale * centre[1]],
            scale,
        }
    }
}

/// Escapes `text` for SVG.
fn escape(text: &str) -> String {
    text.replace('&', "&amp;").replace('<', "&lt;").replace('>', "&gt;")
}

/// Writes the pieces of `strip` in `view` at `placement`, at `opacity`.
fn draw_strip(svg: &mut String, strip: &Strip, view: View, placement: &Placement, opacity: Real) {
    for (v, _, corners, inside_out) in pieces(strip, view) {
        let (fill, edge) = if inside_out {
            (FACE_IN, EDGE_IN)
        } else {
            (FACE_OUT, EDGE_OUT)
        };
        let mut points = String::new();
        for c in corners {
            let [x, y] = placement.pixel(c);
            let _ = write!(points, "{x:.1},{y:.1} ");
        }
        let _ = writeln!(
            svg,
            r#"<polygon data-v="{v}" points="{}" fill="{fill}" stroke="{edge}" stroke-width="0.6" stroke-linejoin="round" opacity="{opacity:.2}"/>"#,
            points.trim_end()
        );
    }
}

/// Opens a panel's group (its frame, its title) with its projection in its attributes.
fn open_panel(svg: &mut String, view: View, placement: &Placement, corner: [Real; 2], size: [Real; 2], title: &str) {
    let _ = writeln!(
        svg,
        r#"<g class="panel" data-view="{}" data-origin-x="{:.4}" data-origin-y="{:.4}" data-scale="{:.6}">"#,
        view.name(),
        placement.origin[0],
        placement.origin[1],
        placement.scale
    );
    let _ = writeln!(
        svg,
        r##"<rect x="{:.1}" y="{:.1}" width="{:.1}" height="{:.1}" fill="none" stroke="#cccccc"/>"##,
        corner[0] + 0.5,
        corner[1] + 0.5,
        size[0] - 1.0,
        size[1] - 1.0
    );
    let _ = writeln!(
        svg,
        r#"<text x="{:.1}" y="{:.1}" font-family="sans-serif" font-size="12">{}</text>"#,
        corner[0] + 6.0,
        corner[1] + 14.0,
        escape(title)
    );
}

/// The SVG document's start, `size` pixels, white, with `title` on top.
fn open_svg(size: [Real; 2], title: &str) -> String {
    let mut svg = String::new();
    let _ = writeln!(
        svg,
        r#"<svg xmlns="http://www.w3.org/2000/svg" width="{:.0}" height="{:.0}" viewBox="0 0 {:.0} {:.0}">"#,
        size[0], size[1], size[0], size[1]
    );
    let _ = writeln!(
        svg,
        r#"<rect width="{:.0}" height="{:.0}" fill="white"/>"#,
        size[0], size[1]
    );
    let _ = writeln!(
        svg,
        r#"<text x="8" y="18" font-family="sans-serif" font-size="14">{}</text>"#,
        escape(title)
    );
    svg
}

/// The legend line at the bottom of a picture (`y` its baseline).
fn legend(svg: &mut String, y: Real, note: &str) {
    let _ = writeln!(
        svg,
        r#"<g font-family="sans-serif" font-size="11"><rect x="8" y="{:.1}" width="12" height="10" fill="{FACE_OUT}"/><text x="24" y="{y:.1}">face outside as in the base arch (Omega2 &gt; 0)</text><rect x="300" y="{:.1}" width="12" height="10" fill="{FACE_IN}"/><text x="316" y="{y:.1}">inside out (Omega2 &lt; 0)</text><text x="480" y="{y:.1}">{}</text></g>"#,
        y - 9.0,
        y - 9.0,
        escape(note)
    );
}

/// How frames are laid out.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Layout {
    /// A grid of small panels: one row per view, one column per frame.
    Panels,
    /// One panel per view with every frame in it, the earlier ones fainter (stroboscopic).
    Overlay,
}

impl Layout {
    /// The layout of a name (`panels`, `overlay`).
    pub fn parse(name: &str) -> Option<Layout> {
        match name.trim() {
            "panels" => Some(Layout::Panels),
            "overlay" => Some(Layout::Overlay),
            _ => None,
        }
    }
}

/// The picture of `frames` in `views` (SVG), with `title` on top.
pub fn picture(frames: &[Frame], views: &[View], layout: Layout, title: &str) -> String {
    let strips: Vec<&Strip> = frames.iter().map(|f| &f.strip).collect();
    let (panel, columns) = match layout {
        Layout::Panels => ([200.0, 170.0], frames.len().max(1)),
        Layout::Overlay => ([460.0, 340.0], 1),
    };
    let top = 26.0;
    let size = [
        (panel[0] * columns as Real).max(640.0),
        top + panel[1] * views.len() as Real + 24.0,
    ];
    let mut svg = open_svg(size, title);
    for (row, &view) in views.iter().enumerate() {
        let y = top + panel[1] * row as Real;
        match layout {
            Layout::Panels => {
                // Fitted once to every frame: one scale across a row, so the frames compare;
                // each column's origin is the first's, moved by the panels before it.
                let first = Placement::fit(&strips, view, [0.0, y], panel);
                for (col, f) in frames.iter().enumerate() {
                    let corner = [panel[0] * col as Real, y];
                    let placement = Placement {
                        origin: [first.origin[0] + corner[0], first.origin[1]],
                        scale: first.scale,
                    };
                    open_panel(
                        &mut svg,
                        view,
                        &placement,
                        corner,
                        panel,
                        &format!("{}, {}", f.label, view.name()),
                    );
                    draw_strip(&mut svg, &f.strip, view, &placement, 1.0);
                    svg.push_str("</g>\n");
                }
            }
            Layout::Overlay => {
                let corner = [0.0, y];
                let placement = Placement::fit(&strips, view, corner, panel);
                let labels: Vec<&str> = frames.iter().map(|f| f.label.as_str()).collect();
                let caption = format!("{}: {}", view.name(), labels.join(", "));
                open_panel(&mut svg, view, &placement, corner, panel, &caption);
                let k = frames.len().max(2) as Real - 1.0;
                for (i, f) in frames.iter().enumerate() {
                    draw_strip(&mut svg, &f.strip, view, &placement, 0.25 + 0.75 * i as Real / k);
                }
                svg.push_str("</g>\n");
            }
        }
    }
    let note = match layout {
        Layout::Panels => "",
        Layout::Overlay => "earlier frames fainter",
    };
    legend(&mut svg, size[1] - 8.0, note);
    svg.push_str("</svg>\n");
    svg
}

/// A SMIL-animated SVG of `frames`, `seconds` for the whole loop, each frame a group of one
/// panel per view side by side; the first frame shows where SMIL does not run.
pub fn animation(frames: &[Frame], views: &[View], seconds: Real, title: &str) -> String {
    let strips: Vec<&Strip> = frames.iter().map(|f| &f.strip).collect();
    let panel = [360.0, 300.0];
    let top = 26.0;
    let size = [(panel[0] * views.len() as Real).max(640.0), top + panel[1] + 24.0];
    let placements: Vec<Placement> = views
        .iter()
        .enumerate()
        .map(|(i, &v)| Placement::fit(&strips, v, [panel[0] * i as Real, top], panel))
        .collect();
    let mut svg = open_svg(size, title);
    let k = frames.len().max(1);
    for (i, f) in frames.iter().enumerate() {
        let display = if i == 0 { "inline" } else { "none" };
        let _ = writeln!(svg, r#"<g class="frame" display="{display}">"#);
        let (values, times) = if i == 0 {
            ("inline;none".to_string(), format!("0;{:.6}", 1.0 / k as Real))
        } else {
            (
                "none;inline;none".to_string(),
                format!("0;{:.6};{:.6}", i as Real / k as Real, (i + 1) as Real / k as Real),
            )
        };
        let _ = writeln!(
            svg,
            r#"<animate attributeName="display" values="{values}" keyTimes="{times}" dur="{seconds:.3}s" calcMode="discrete" repeatCount="indefinite"/>"#
        );
        for (j, &view) in views.iter().enumerate() {
            let corner = [panel[0] * j as Real, top];
            open_panel(
                &mut svg,
                view,
                &placements[j],
                corner,
                panel,
                &format!("{}, {}", f.label, view.name()),
            );
            draw_strip(&mut svg, &f.strip, view, &placements[j], 1.0);
            svg.push_str("</g>\n");
        }
        svg.push_str("</g>\n");
    }
    legend(&mut svg, size[1] - 8.0, "");
    svg.push_str("</svg>\n");
    svg
}

/// The `count` frames of `times` (ascending) nearest to evenly spaced instants from `from`
/// to `to` (both included), as indices, without repeats.
pub fn evenly(times: &[Real], from: Real, to: Real, count: usize) -> Vec<usize> {
    let mut picked: Vec<usize> = (0..count)
        .map(|i| {
            let t = if count > 1 {
                from + (to - from) * i as Real / (count - 1) as Real
            } else {
                from
            };
            nearest(times, t)
        })
        .collect();
    picked.dedup();
    picked
}

/// The index of the entry of `times` (ascending, not empty) nearest to `t`.
pub fn nearest(times: &[Real], t: Real) -> usize {
    let k = times.partition_point(|&x| x < t);
    if k == 0 {
        0
    } else if k == times.len() || (t - times[k - 1]) <= (times[k] - t) {
        k - 1
    } else {
        k
    }
}
