//! # synhand-render
//!
//! Any hand's posture as a 3-D capsule figure, projected orthographically from a chosen viewpoint
//! and written as SVG; several postures side by side as a contact sheet (one common scale, so
//! frames compare). Hands with a kinematic tree (URDF, SynGrasp models) draw their skeleton, the
//! segments between link origins, cropped to the ball the fingers move in (no forearm), and a
//! palm polygon; hands known only by their reference points draw those. With an object, the
//! points where the fingers touch it are ringed ([`Figure::show_object`], contacts as the grasp
//! analysis finds them). SVG is text: no drawing library.

use nalgebra::{Point3, Vector3};
use std::fmt::Write;
use synhand_core::{HandError, HandKinematics};

/// Where the figure is seen from: azimuth about the base frame's z axis and elevation above its
/// x–y plane, degrees (the only angles in degrees here: they are a user's viewpoint).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct View {
    pub azimuth_deg: f64,
    pub elevation_deg: f64,
}

impl Default for View {
    fn default() -> Self {
        Self {
            azimuth_deg: 30.0,
            elevation_deg: 25.0,
        }
    }
}

impl View {
    /// Parses `"az,el"` (degrees).
    pub fn parse(s: &str) -> Result<Self, String> {
        let v: Vec<f64> = s
            .split(',')
            .map(|x| x.trim().parse::<f64>())
            .collect::<Result<_, _>>()
            .map_err(|_| format!("view `{s}`: expected `azimuth,elevation` in degrees"))?;
        match v[..] {
            [a, e] if a.is_finite() && (-90.0..=90.0).contains(&e) => Ok(Self {
                azimuth_deg: a,
                elevation_deg: e,
            }),
            _ => Err(format!(
                "view `{s}`: expected `azimuth,elevation` with elevation in [-90, 90]"
            )),
        }
    }

    /// Screen axes (right, up) and the direction toward the viewer.
    fn basis(&self) -> (Vector3<f64>, Vector3<f64>, Vector3<f64>) {
        let (a, e) = (
            self.azimuth_deg.to_radians(),
            self.elevation_deg.to_radians(),
        );
        let toward = Vector3::new(e.cos() * a.cos(), e.cos() * a.sin(), e.sin());
        let mut right = Vector3::z().cross(&toward);
        if right.norm() < 1e-9 {
            right = Vector3::x();
        }
        let right = right.normalize();
        let up = toward.cross(&right);
        (right, up, toward)
    }
}

/// What is drawn of one posture.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct Figure {
    pub title: String,
    pub segments: Vec<[Point3<f64>; 2]>,
    pub points: Vec<(String, Point3<f64>)>,
    /// Thin grey lines drawn behind the hand: an object's wireframe ([`object_wire`]).
    pub outline: Vec<[Point3<f64>; 2]>,
    /// The palm as a polygon ([`palm_outline`]), drawn filled behind the fingers.
    pub palm: Vec<Point3<f64>>,
    /// Where the hand touches the object ([`Figure::show_object`]), drawn as rings on top.
    pub contacts: Vec<Point3<f64>>,
    /// The finger pieces as capsules: each segment and its radius from the hand's collision
    /// geometry ([`FingerChain::capsule_radii`](synhand_core::FingerChain::capsule_radii)),
    /// metres. The SVG draws the skeleton; the 3-D viewer draws these.
    pub capsules: Vec<([Point3<f64>; 2], f64)>,
}

/// A finger piece whose capsule lies this close to an object's surface touches it (metres).
pub const CONTACT_TOLERANCE: f64 = 1.5e-3;

impl Figure {
    /// Adds `object` (its wireframe) and the points where `hand` at `q` touches it: every finger
    /// piece within [`CONTACT_TOLERANCE`] of the surface, as the grasp analysis finds them
    /// ([`synhand_grasp::contacts::touching`]).
    pub fn show_object(
        &mut self,
        hand: &dyn HandKinematics,
        q: &[f64],
        object: &synhand_core::contact::Object,
    ) {
        self.outline = object_wire(object);
        self.contacts = synhand_grasp::contacts::touching(
            hand,
            q,
            object,
            synhand_core::contact::DEFAULT_FINGER_RADIUS,
            CONTACT_TOLERANCE,
        )
        .map(|c| c.iter().map(|c| c.point).collect())
        .unwrap_or_default();
    }
}

/// The ball the fingers move in: the centroid of their chain points and 1.15 × the farthest of
/// them. Links beyond it (a forearm) are cropped from pictures ([`clip_to_ball`]).
pub fn finger_ball(points: &[Point3<f64>]) -> Option<(Point3<f64>, f64)> {
    if points.is_empty() {
        return None;
    }
    let c = Point3::from(
        points.iter().fold(Vector3::zeros(), |a, p| a + p.coords) / points.len() as f64,
    );
    let r = points.iter().map(|p| (p - c).norm()).fold(0.0, f64::max);
    (r > 0.0).then_some((c, 1.15 * r))
}

/// The part of segment `a`–`b` inside the ball (`c`, `r`), if any.
pub fn clip_to_ball(
    a: Point3<f64>,
    b: Point3<f64>,
    c: &Point3<f64>,
    r: f64,
) -> Option<(Point3<f64>, Point3<f64>)> {
    let d = b - a;
    let (dd, f) = (d.norm_squared(), a - c);
    if dd < 1e-24 {
        return ((a - c).norm() <= r).then_some((a, b));
    }
    // |a + t d - c|^2 = r^2
    let (bq, cq) = (f.dot(&d) / dd, (f.norm_squared() - r * r) / dd);
    let disc = bq * bq - cq;
    if disc < 0.0 {
        return None;
    }
    let (t0, t1) = ((-bq - disc.sqrt()).max(0.0), (-bq + disc.sqrt()).min(1.0));
    (t0 < t1).then(|| (a + d * t0, a + d * t1))
}

/// The palm as a flat polygon: the convex hull of the given points (each finger's first joint)
/// in their best-fit plane (the normal is the covariance's least eigenvector), in order round
/// it. Empty when fewer than three points span a plane.
pub fn palm_outline(points: &[Point3<f64>]) -> Vec<Point3<f64>> {
    if points.len() < 3 {
        return Vec::new();
    }
    let c = points.iter().fold(Vector3::zeros(), |a, p| a + p.coords) / points.len() as f64;
    let cov = points.iter().fold(nalgebra::Matrix3::zeros(), |a, p| {
        let d = p.coords - c;
        a + d * d.transpose()
    });
    let eig = cov.symmetric_eigen();
    let mut order = [0usize, 1, 2];
    order.sort_by(|a, b| eig.eigenvalues[*b].total_cmp(&eig.eigenvalues[*a]));
    if eig.eigenvalues[order[1]] < 1e-10 {
        return Vec::new();
    }
    let (u, v) = (
        eig.eigenvectors.column(order[0]).into_owned(),
        eig.eigenvectors.column(order[1]).into_owned(),
    );
    // Andrew's monotone chain in the (u, v) plane.
    type P = (f64, f64, Point3<f64>);
    let mut pts: Vec<P> = points
        .iter()
        .map(|p| ((p.coords - c).dot(&u), (p.coords - c).dot(&v), *p))
        .collect();
    pts.sort_by(|a, b| a.0.total_cmp(&b.0).then(a.1.total_cmp(&b.1)));
    let cross = |o: &P, a: &P, b: &P| (a.0 - o.0) * (b.1 - o.1) - (a.1 - o.1) * (b.0 - o.0);
    let mut hull: Vec<P> = Vec::new();
    for pass in 0..2 {
        let start = hull.len();
        let it: Box<dyn Iterator<Item = &P>> = if pass == 0 {
            Box::new(pts.iter())
        } else {
            Box::new(pts.iter().rev())
        };
        for p in it {
            while hull.len() >= start + 2
                && cross(&hull[hull.len() - 2], &hull[hull.len() - 1], p) <= 0.0
            {
                hull.pop();
            }
            hull.push(*p);
        }
        hull.pop();
    }
    hull.into_iter().map(|h| h.2).collect()
}

/// The wireframe of an object primitive: a sphere's three great circles, a cylinder's two rims
/// and eight generators, a box's twelve edges.
pub fn object_wire(object: &synhand_core::contact::Object) -> Vec<[Point3<f64>; 2]> {
    use synhand_core::contact::Shape;
    const N: usize = 32;
    let circle = |r: f64, z: f64, plane: usize| -> Vec<[Point3<f64>; 2]> {
        let at = |k: usize| {
            let a = std::f64::consts::TAU * k as f64 / N as f64;
            let (c, s) = (r * a.cos(), r * a.sin());
            match plane {
                0 => Point3::new(c, s, z),
                1 => Point3::new(c, z, s),
                _ => Point3::new(z, c, s),
            }
        };
        (0..N).map(|k| [at(k), at(k + 1)]).collect()
    };
    let local: Vec<[Point3<f64>; 2]> = match object.shape {
        Shape::Sphere { radius } => (0..3).flat_map(|p| circle(radius, 0.0, p)).collect(),
        Shape::Cylinder { radius, height } => {
            let h = 0.5 * height;
            let mut w = circle(radius, -h, 0);
            w.extend(circle(radius, h, 0));
            w.extend((0..8).map(|k| {
                let a = std::f64::consts::TAU * k as f64 / 8.0;
                let (x, y) = (radius * a.cos(), radius * a.sin());
                [Point3::new(x, y, -h), Point3::new(x, y, h)]
            }));
            w
        }
        Shape::Box { size } => {
            let c = |i: usize| {
                Point3::new(
                    size[0] * ((i & 1) as f64 - 0.5),
                    size[1] * (((i >> 1) & 1) as f64 - 0.5),
                    size[2] * (((i >> 2) & 1) as f64 - 0.5),
                )
            };
            (0..8)
                .flat_map(|i| [1, 2, 4].map(|b| (i, i | b)))
                .filter(|(i, j)| i != j)
                .map(|(i, j)| [c(i), c(j)])
                .collect()
        }
    };
    local
        .into_iter()
        .map(|[a, b]| [object.pose * a, object.pose * b])
        .collect()
}

/// The figure of `hand` at actuator values `q_a`.
pub fn figure(
    hand: &dyn HandKinematics,
    q_a: &[f64],
    title: impl Into<String>,
) -> Result<Figure, HandError> {
    let chains = hand.finger_chains(q_a)?;
    let bases: Vec<Point3<f64>> = chains
        .iter()
        .filter_map(|c| c.points.first().copied())
        .collect();
    let finger_points: Vec<Point3<f64>> = chains
        .iter()
        .flat_map(|c| c.points.iter().copied())
        .collect();
    let capsules = chains
        .iter()
        .flat_map(|c| {
            let radii = c.capsule_radii(synhand_core::contact::DEFAULT_FINGER_RADIUS);
            c.points
                .windows(2)
                .zip(radii)
                .map(|(w, r)| ([w[0], w[1]], r))
                .collect::<Vec<_>>()
        })
        .collect();
    // Links outside the fingers' ball (a forearm) are cropped.
    let ball = finger_ball(&finger_points);
    let segments = hand
        .skeleton(q_a)?
        .into_iter()
        .filter_map(|[a, b]| match ball {
            Some((c, r)) => clip_to_ball(a, b, &c, r).map(|(a, b)| [a, b]),
            None => Some([a, b]),
        })
        .collect();
    let mut pts = vec![Point3::origin(); hand.reference_points().len()];
    hand.reference_positions(q_a, &mut pts)?;
    Ok(Figure {
        title: title.into(),
        segments,
        points: hand
            .reference_points()
            .iter()
            .map(|r| r.name.clone())
            .zip(pts)
            .collect(),
        outline: Vec::new(),
        palm: palm_outline(&bases),
        contacts: Vec::new(),
        capsules,
    })
}

const CELL: f64 = 320.0;
const TITLE_H: f64 = 26.0;

fn bounds(frames: &[Figure], view: &View) -> (f64, f64, f64, f64) {
    let (r, u, _) = view.basis();
    let (mut x0, mut x1, mut y0, mut y1) = (
        f64::INFINITY,
        f64::NEG_INFINITY,
        f64::INFINITY,
        f64::NEG_INFINITY,
    );
    let mut add = |p: &Point3<f64>| {
        let (x, y) = (p.coords.dot(&r), p.coords.dot(&u));
        x0 = x0.min(x);
        x1 = x1.max(x);
        y0 = y0.min(y);
        y1 = y1.max(y);
    };
    for f in frames {
        for s in f.segments.iter().chain(&f.outline) {
            add(&s[0]);
            add(&s[1]);
        }
        for p in f.points.iter().map(|(_, p)| p).chain(&f.palm) {
            add(p);
        }
    }
    if !x0.is_finite() {
        return (-0.1, 0.1, -0.1, 0.1);
    }
    (x0, x1, y0, y1)
}

fn esc(s: &str) -> String {
    s.replace('&', "&amp;")
        .replace('<', "&lt;")
        .replace('>', "&gt;")
}

/// Draws `frames` in a grid of `columns`, all at one scale. Returns the SVG text.
pub fn contact_sheet(frames: &[Figure], view: &View, columns: usize) -> String {
    let cols = columns.max(1).min(frames.len().max(1));
    let rows = frames.len().div_ceil(cols).max(1);
    let (w, h) = (cols as f64 * CELL, rows as f64 * (CELL + TITLE_H));
    let (x0, x1, y0, y1) = bounds(frames, view);
    let span = (x1 - x0).max(y1 - y0).max(1e-6);
    let scale = 0.84 * CELL / span; // px per metre
    let (r, u, toward) = view.basis();
    let mut o = String::new();
    let _ = writeln!(
        o,
        r#"<svg xmlns="http://www.w3.org/2000/svg" width="{w}" height="{h}" viewBox="0 0 {w} {h}" font-family="sans-serif">"#
    );
    let _ = writeln!(o, r#"<rect width="{w}" height="{h}" fill="white"/>"#);
    let capsule = (0.009 * scale).clamp(2.0, 14.0);
    for (k, f) in frames.iter().enumerate() {
        let (cx, cy) = (
            (k % cols) as f64 * CELL,
            (k / cols) as f64 * (CELL + TITLE_H),
        );
        let to_px = |p: &Point3<f64>| {
            let x = cx
                + 0.08 * CELL
                + (p.coords.dot(&r) - x0) * scale
                + 0.5 * (0.84 * CELL - (x1 - x0) * scale);
            let y = cy
                + TITLE_H
                + 0.08 * CELL
                + (y1 - p.coords.dot(&u)) * scale
                + 0.5 * (0.84 * CELL - (y1 - y0) * scale);
            (x, y)
        };
        // Titles fit their cell: the font shrinks for long ones (about 0.55 em a character).
        let chars = f.title.chars().count().max(1) as f64;
        let size = (((CELL - 16.0) / (0.56 * chars)).min(14.0)).max(8.0);
        // At the smallest size a title still too long is squeezed to the cell's width.
        let squeeze = if 0.56 * chars * size > CELL - 16.0 {
            format!(
                r#" textLength="{:.0}" lengthAdjust="spacingAndGlyphs""#,
                CELL - 16.0
            )
        } else {
            String::new()
        };
        let _ = writeln!(
            o,
            r##"<text x="{:.1}" y="{:.1}" font-size="{size:.1}" fill="#222"{squeeze}>{}</text>"##,
            cx + 8.0,
            cy + 18.0,
            esc(&f.title)
        );
        if f.palm.len() >= 3 {
            let pts: Vec<String> = f
                .palm
                .iter()
                .map(|p| {
                    let (x, y) = to_px(p);
                    format!("{x:.1},{y:.1}")
                })
                .collect();
            let _ = writeln!(
                o,
                r##"<polygon points="{}" fill="#9ab" fill-opacity="0.45" stroke="#789" stroke-width="1"/>"##,
                pts.join(" ")
            );
        }
        for s in &f.outline {
            let (ax, ay) = to_px(&s[0]);
            let (bx, by) = to_px(&s[1]);
            let _ = writeln!(
                o,
                r##"<line x1="{ax:.1}" y1="{ay:.1}" x2="{bx:.1}" y2="{by:.1}" stroke="#999" stroke-width="1"/>"##
            );
        }
        // far segments first; shade by depth
        let mut segs: Vec<(f64, &[Point3<f64>; 2])> = f
            .segments
            .iter()
            .map(|s| (0.5 * (s[0].coords + s[1].coords).dot(&toward), s))
            .collect();
        segs.sort_by(|a, b| a.0.partial_cmp(&b.0).unwrap_or(std::cmp::Ordering::Equal));
        let (dmin, dmax) = segs
            .iter()
            .fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), s| {
                (a.min(s.0), b.max(s.0))
            });
        for (d, s) in &segs {
            let t = if dmax > dmin {
                (d - dmin) / (dmax - dmin)
            } else {
                1.0
            };
            let shade = (150.0 - 90.0 * t) as u8;
            let (ax, ay) = to_px(&s[0]);
            let (bx, by) = to_px(&s[1]);
            let _ = writeln!(
                o,
                r#"<line x1="{ax:.1}" y1="{ay:.1}" x2="{bx:.1}" y2="{by:.1}" stroke="rgb({shade},{},{})" stroke-width="{capsule:.1}" stroke-linecap="round"/>"#,
                shade as u16 + 30,
                shade as u16 + 60
            );
        }
        for (name, p) in &f.points {
            let (x, y) = to_px(p);
            let _ = writeln!(
                o,
                r##"<circle cx="{x:.1}" cy="{y:.1}" r="{:.1}" fill="#d33"><title>{}</title></circle>"##,
                (0.45 * capsule).max(2.5),
                esc(name)
            );
        }
        for p in &f.contacts {
            let (x, y) = to_px(p);
            let _ = writeln!(
                o,
                r##"<circle cx="{x:.1}" cy="{y:.1}" r="{:.1}" fill="#f5c400" stroke="#222" stroke-width="1.2"><title>contact</title></circle>"##,
                (0.45 * capsule).max(3.0)
            );
        }
        // axis triad of the base frame
        let (ox, oy) = (cx + 24.0, cy + CELL + TITLE_H - 20.0);
        for (axis, color, label) in [
            (Vector3::x(), "#c22", "x"),
            (Vector3::y(), "#2a2", "y"),
            (Vector3::z(), "#22c", "z"),
        ] {
            let (dx, dy) = (axis.dot(&r) * 16.0, -axis.dot(&u) * 16.0);
            let _ = writeln!(
                o,
                r#"<line x1="{ox:.1}" y1="{oy:.1}" x2="{:.1}" y2="{:.1}" stroke="{color}" stroke-width="2"/>"#,
                ox + dx,
                oy + dy
            );
            let _ = writeln!(
                o,
                r#"<text x="{:.1}" y="{:.1}" font-size="10" fill="{color}">{label}</text>"#,
                ox + dx * 1.3,
                oy + dy * 1.3 + 3.0
            );
        }
    }
    let bar_m = nice_length(span / 4.0);
    let _ = writeln!(
        o,
        r##"<line x1="{:.1}" y1="{:.1}" x2="{:.1}" y2="{:.1}" stroke="#555" stroke-width="2"/><text x="{:.1}" y="{:.1}" font-size="10" fill="#555">{} mm</text>"##,
        w - 20.0 - bar_m * scale,
        h - 12.0,
        w - 20.0,
        h - 12.0,
        w - 20.0 - bar_m * scale,
        h - 16.0,
        (bar_m * 1000.0).round()
    );
    o.push_str("</svg>\n");
    o
}

/// 1, 2 or 5 times a power of ten, not above `x`.
fn nice_length(x: f64) -> f64 {
    let p = 10f64.powf(x.log10().floor());
    [5.0, 2.0, 1.0]
        .iter()
        .map(|m| m * p)
        .find(|v| *v <= x)
        .unwrap_or(p)
}

/// One figure as SVG.
pub fn svg(fig: &Figure, view: &View) -> String {
    contact_sheet(std::slice::from_ref(fig), view, 1)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn views_parse_and_reject() {
        assert_eq!(
            View::parse("10, -20").unwrap(),
            View {
                azimuth_deg: 10.0,
                elevation_deg: -20.0
            }
        );
        assert!(View::parse("10").is_err());
        assert!(View::parse("0,120").is_err());
    }

    #[test]
    fn object_wires_lie_on_the_surface() {
        use synhand_core::contact::{Object, Shape};
        let pose =
            nalgebra::Isometry3::new(Vector3::new(0.1, 0.0, 0.2), Vector3::new(0.3, 0.0, 0.0));
        for (shape, lines) in [
            (Shape::Sphere { radius: 0.02 }, 96),
            (
                Shape::Cylinder {
                    radius: 0.033,
                    height: 0.115,
                },
                72,
            ),
            (
                Shape::Box {
                    size: [0.01, 0.02, 0.03],
                },
                12,
            ),
        ] {
            let o = Object::new(shape, pose).unwrap();
            let w = object_wire(&o);
            assert_eq!(w.len(), lines, "{shape:?}");
            for [a, b] in &w {
                assert!(o.signed_distance(a).abs() < 1e-12, "{shape:?}");
                assert!(o.signed_distance(b).abs() < 1e-12, "{shape:?}");
            }
        }
    }

    #[test]
    fn the_palm_is_the_hull_of_the_finger_bases() {
        let p = |x, y| Point3::new(x, y, 0.0);
        // A square with one point inside: the hull is the square, in order round it.
        let h = palm_outline(&[
            p(0.0, 0.0),
            p(1.0, 0.0),
            p(0.5, 0.4),
            p(1.0, 1.0),
            p(0.0, 1.0),
        ]);
        assert_eq!(h.len(), 4);
        assert!(!h.contains(&p(0.5, 0.4)));
        for w in 0..4 {
            let (a, b) = (h[w], h[(w + 1) % 4]);
            assert!(((a - b).norm() - 1.0).abs() < 1e-12, "an edge: {a} {b}");
        }
        assert!(palm_outline(&[p(0.0, 0.0), p(1.0, 0.0), p(2.0, 0.0)]).is_empty());
    }

    #[test]
    fn a_forearm_is_cropped_at_the_ball() {
        let c = Point3::origin();
        let z = |x, z| Point3::new(x, 0.0, z);
        let (a, b) = clip_to_ball(z(0.0, -5.0), z(0.0, 0.5), &c, 1.0).unwrap();
        assert!((a.z + 1.0).abs() < 1e-12 && (b.z - 0.5).abs() < 1e-12);
        assert!(clip_to_ball(z(2.0, -5.0), z(2.0, 5.0), &c, 1.0).is_none());
    }

    #[test]
    fn a_long_title_is_shrunk_to_its_cell() {
        let f = Figure {
            title: "x".repeat(200),
            segments: vec![[Point3::origin(), Point3::new(0.0, 0.0, 0.1)]],
            ..Figure::default()
        };
        let s = svg(&f, &View::default());
        assert!(
            s.contains(r#"font-size="8.0""#) && s.contains("textLength=\"304\""),
            "{s}"
        );
    }

    #[test]
    fn a_sheet_has_one_title_per_frame_and_every_segment() {
        let f = Figure {
            title: "a<b".into(),
            segments: vec![
                [Point3::origin(), Point3::new(0.0, 0.0, 0.1)],
                [Point3::new(0.0, 0.0, 0.1), Point3::new(0.0, 0.05, 0.15)],
            ],
            points: vec![("tip".into(), Point3::new(0.0, 0.05, 0.15))],
            ..Figure::default()
        };
        let s = contact_sheet(&[f.clone(), f], &View::default(), 2);
        assert_eq!(
            s.matches("<text x").count()
                - s.matches(">x</text>").count()
                - s.matches(">y</text>").count()
                - s.matches(">z</text>").count(),
            3
        ); // 2 titles + scale bar
        assert!(s.contains("a&lt;b"));
        assert_eq!(s.matches("stroke-linecap").count(), 4);
        assert_eq!(s.matches("<circle").count(), 2);
    }
}
