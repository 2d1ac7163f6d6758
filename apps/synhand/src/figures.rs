//! `synhand synergy-figures`: the pictures of the PCA and GPLVM synergies (Xu et al., Fig. 3–4)
//! as SVG, drawn with plotters (axes, ticks, units, legends): the GPLVM latent space with the
//! predictive variance (Eq. 16) as colour and a colour bar, the postures and interpolants marked;
//! the PCA singular values (Fig. 3a); the PCA actuation zone in the synergy plane (the inputs
//! whose posture stays within the joint limits, Fig. 3b) with each posture's plain encoding and
//! its limit-constrained one (Eq. 19), and the three sets' zones overlaid.
//!
//! Every chart names its axes ([`X_AXIS_LATENT`] and the like); the figures test checks that
//! each written chart carries them.

use plotters::coord::Shift;
use plotters::prelude::*;
use synhand_core::{HandKinematics, PostureSet, SynergySource};

/// Axis titles, one place for the figures and their test.
pub const X_AXIS_SYNERGY: &str = "synergy input z1 (rad)";
pub const Y_AXIS_SYNERGY: &str = "synergy input z2 (rad)";
pub const X_AXIS_LATENT: &str = "latent coordinate x1";
pub const Y_AXIS_LATENT: &str = "latent coordinate x2";
pub const X_AXIS_COMPONENT: &str = "principal component i";
pub const Y_AXIS_SINGULAR: &str = "singular value (deg)";
pub const Y_AXIS_VARIANCE: &str = "predictive variance, Eq. 16 (deg²)";
pub const X_AXIS_TIME: &str = "time (s)";
pub const Y_AXIS_ANGLE: &str = "sphere-velocity angle (deg)";
pub const X_AXIS_OUTPUT: &str = "output (synergy coordinate)";
pub const Y_AXIS_CORRELATION: &str = "correlation, predicted vs measured";

type Area<'a> = DrawingArea<SVGBackend<'a>, Shift>;

fn e<E: std::fmt::Debug>(err: E) -> String {
    format!("drawing the figure: {err:?}")
}

const SET_COLOURS: [RGBColor; 3] = [
    RGBColor(51, 102, 170),
    RGBColor(204, 102, 51),
    RGBColor(51, 153, 85),
];

/// A chart area with a title above and a note (the caption) below, both wrapped to fit.
fn frame<'a>(root: &Area<'a>, title: &str, note: &str) -> Result<Area<'a>, String> {
    root.fill(&WHITE).map_err(e)?;
    let (w, h) = root.dim_in_pixel();
    let note_lines = wrap(note, (w as usize).saturating_sub(20) * 10 / 55);
    let foot = 8 + 13 * note_lines.len() as u32;
    let (body, bottom) = root.split_vertically(h - foot);
    for (k, l) in note_lines.iter().enumerate() {
        bottom
            .draw_text(
                l,
                &("sans-serif", 11).into_font().color(&RGBColor(85, 85, 85)),
                (10, 2 + 13 * k as i32),
            )
            .map_err(e)?;
    }
    let title_lines = wrap(title, (w as usize).saturating_sub(20) / 8);
    let head = 6 + 18 * title_lines.len() as u32;
    let (top, body) = body.split_vertically(head);
    for (k, l) in title_lines.iter().enumerate() {
        top.draw_text(
            l,
            &("sans-serif", 15).into_text_style(&top),
            (10, 4 + 18 * k as i32),
        )
        .map_err(e)?;
    }
    Ok(body)
}

/// Greedy word wrap at `width` characters.
fn wrap(s: &str, width: usize) -> Vec<String> {
    let mut out = Vec::new();
    let mut line = String::new();
    for word in s.split_whitespace() {
        if !line.is_empty() && line.len() + 1 + word.len() > width.max(10) {
            out.push(std::mem::take(&mut line));
        }
        if !line.is_empty() {
            line.push(' ');
        }
        line.push_str(word);
    }
    if !line.is_empty() {
        out.push(line);
    }
    out
}

/// Each posture's name for a chart: its id and, where the table has a `label` column, the label
/// (`P2 cup`).
pub fn posture_names(set: &PostureSet) -> Vec<String> {
    let labels = set.metadata("label");
    set.labels
        .iter()
        .enumerate()
        .map(|(n, id)| match labels.and_then(|l| l.get(n)) {
            Some(l) if !l.is_empty() && l != id => format!("{id} {}", l.replace('_', " ")),
            _ => id.clone(),
        })
        .collect()
}

/// Places labels next to their points without overlapping each other: of four offsets round each
/// point, the first whose box (estimated at 6 px a character) meets no label placed before.
fn place_labels(points: &[(i32, i32)], labels: &[String]) -> Vec<(i32, i32)> {
    let mut placed: Vec<[i32; 4]> = Vec::new();
    let mut out = Vec::new();
    for (&(x, y), l) in points.iter().zip(labels) {
        let w = 6 * l.chars().count() as i32 + 2;
        let h = 11;
        let candidates = [
            (6, -14),
            (6, 4),
            (-6 - w, -14),
            (-6 - w, 4),
            (-w / 2, -20),
            (-w / 2, 8),
            (8, -5),
            (-8 - w, -5),
            (6, -28),
            (6, 18),
            (-6 - w, -28),
            (-6 - w, 18),
            (-w / 2, -34),
            (-w / 2, 22),
        ];
        let overlaps = |b: &[i32; 4]| {
            placed
                .iter()
                .filter(|p| b[0] < p[2] && p[0] < b[2] && b[1] < p[3] && p[1] < b[3])
                .count()
        };
        let best = candidates
            .iter()
            .map(|(dx, dy)| [x + dx, y + dy, x + dx + w, y + dy + h])
            .min_by_key(overlaps)
            .expect("candidates");
        placed.push(best);
        out.push((best[0] - x, best[1] - y));
    }
    out
}

/// Draws postures as red dots with their labels placed apart.
fn mark_postures<DB: DrawingBackend>(
    chart: &mut ChartContext<'_, DB, Plane>,
    pts: &[(f64, f64)],
    labels: &[String],
    series: &str,
    label_colour: RGBColor,
) -> Result<(), String> {
    let px: Vec<(i32, i32)> = pts.iter().map(|p| chart.backend_coord(p)).collect();
    let offsets = place_labels(&px, labels);
    let red = RGBColor(200, 30, 30);
    chart
        .draw_series(pts.iter().map(|p| Circle::new(*p, 4, red.filled())))
        .map_err(e)?
        .label(series)
        .legend(move |(x, y)| Circle::new((x + 8, y), 4, red.filled()));
    chart
        .draw_series(pts.iter().zip(labels).zip(&offsets).map(|((p, l), o)| {
            EmptyElement::at(*p)
                + Text::new(
                    l.clone(),
                    *o,
                    ("sans-serif", 10).into_font().color(&label_colour),
                )
        }))
        .map_err(e)?;
    Ok(())
}

type Plane =
    Cartesian2d<plotters::coord::types::RangedCoordf64, plotters::coord::types::RangedCoordf64>;

/// The series' legend, in one style for every chart.
fn legend<'a, DB: DrawingBackend + 'a>(
    chart: &mut ChartContext<'a, DB, Plane>,
    position: SeriesLabelPosition,
) -> Result<(), String> {
    chart
        .configure_series_labels()
        .position(position)
        .background_style(WHITE.mix(0.85))
        .border_style(BLACK)
        .label_font(("sans-serif", 11))
        .draw()
        .map_err(e)
}

/// A colour map from dark blue (low) through teal and green to yellow (high), `t` in [0, 1].
fn colour_map(t: f64) -> RGBColor {
    const STOPS: [(f64, [f64; 3]); 5] = [
        (0.0, [33.0, 30.0, 90.0]),
        (0.25, [40.0, 90.0, 150.0]),
        (0.5, [30.0, 150.0, 140.0]),
        (0.75, [120.0, 200.0, 90.0]),
        (1.0, [250.0, 230.0, 60.0]),
    ];
    let t = t.clamp(0.0, 1.0);
    let k = STOPS.iter().position(|s| s.0 >= t).unwrap_or(4).max(1);
    let (a, b) = (STOPS[k - 1], STOPS[k]);
    let s = (t - a.0) / (b.0 - a.0);
    let c = |i: usize| (a.1[i] + s * (b.1[i] - a.1[i])) as u8;
    RGBColor(c(0), c(1), c(2))
}

fn bounds(points: impl Iterator<Item = (f64, f64)>) -> (f64, f64, f64, f64) {
    let mut b = (
        f64::INFINITY,
        f64::NEG_INFINITY,
        f64::INFINITY,
        f64::NEG_INFINITY,
    );
    for (x, y) in points {
        b = (b.0.min(x), b.1.max(x), b.2.min(y), b.3.max(y));
    }
    let (mx, my) = (0.2 * (b.1 - b.0).max(1e-6), 0.2 * (b.3 - b.2).max(1e-6));
    (b.0 - mx, b.1 + mx, b.2 - my, b.3 + my)
}

/// The latent space of a GPLVM source, the predictive variance (Eq. 16) as colour with a colour
/// bar, the postures (red) and the back-constraint's interpolants (white dots, Eq. 20) marked.
pub fn latent_space(
    src: &synhand_gplvm::GplvmSource,
    labels: &[String],
    title: &str,
) -> Result<String, String> {
    let pts = src.original_latent();
    let all = &src.model().latent;
    let (x0, x1, y0, y1) = bounds(all.iter().map(|p| (p[0], p[1])));
    const G: usize = 70;
    let (dx, dy) = ((x1 - x0) / G as f64, (y1 - y0) / G as f64);
    let mut cells = Vec::with_capacity(G * G);
    for j in 0..G {
        for i in 0..G {
            let z = [x0 + (i as f64 + 0.5) * dx, y0 + (j as f64 + 0.5) * dy];
            cells.push((z, src.variance(&z)));
        }
    }
    let (vmin, vmax) = cells
        .iter()
        .fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), (_, v)| {
            (a.min(*v), b.max(*v))
        });
    let span = (vmax - vmin).max(1e-12);
    let interpolants = all.len() - pts.len();
    let note = format!(
        "Colour: the predictive variance of the latent point's posture (Eq. 16), dark = confident. \
         Red: the {} postures' latent points. {}",
        pts.len(),
        if interpolants == 0 {
            "This model was fitted without interpolants (Eq. 20).".to_string()
        } else {
            format!("White: the {interpolants} interpolants the back-constraint was fitted on (Eq. 20).")
        }
    );
    let mut svg = String::new();
    {
        let root = SVGBackend::with_string(&mut svg, (640, 600)).into_drawing_area();
        let body = frame(&root, title, &note)?;
        let (w, _) = body.dim_in_pixel();
        let (plot, bar) = body.split_horizontally(w - 110);
        let mut chart = ChartBuilder::on(&plot)
            .margin(8)
            .x_label_area_size(40)
            .y_label_area_size(55)
            .build_cartesian_2d(x0..x1, y0..y1)
            .map_err(e)?;
        chart
            .configure_mesh()
            .disable_mesh()
            .x_desc(X_AXIS_LATENT)
            .y_desc(Y_AXIS_LATENT)
            .label_style(("sans-serif", 11))
            .draw()
            .map_err(e)?;
        chart
            .draw_series(cells.iter().map(|(z, v)| {
                let c = colour_map(((v - vmin) / span).sqrt());
                Rectangle::new(
                    [
                        (z[0] - dx / 2.0, z[1] - dy / 2.0),
                        (z[0] + dx / 2.0, z[1] + dy / 2.0),
                    ],
                    c.filled(),
                )
            }))
            .map_err(e)?;
        if interpolants > 0 {
            chart
                .draw_series(
                    all[pts.len()..]
                        .iter()
                        .map(|p| Circle::new((p[0], p[1]), 2, WHITE.filled())),
                )
                .map_err(e)?
                .label("interpolants (Eq. 20)")
                .legend(|(x, y)| Circle::new((x + 8, y), 3, BLACK.stroke_width(1)));
        }
        let marks: Vec<(f64, f64)> = pts.iter().map(|p| (p[0], p[1])).collect();
        mark_postures(&mut chart, &marks, labels, "postures", WHITE)?;
        legend(&mut chart, SeriesLabelPosition::MiddleRight)?;
        // The colour bar: the variance's range, in the map's square-root scale.
        let mut cb = ChartBuilder::on(&bar)
            .margin_top(8)
            .margin_bottom(48)
            .margin_right(8)
            .y_label_area_size(62)
            .build_cartesian_2d(0.0..1.0, vmin..vmax)
            .map_err(e)?;
        cb.configure_mesh()
            .disable_mesh()
            .disable_x_axis()
            .y_desc(Y_AXIS_VARIANCE)
            .y_labels(6)
            .y_label_formatter(&|v| format!("{v:.0}"))
            .label_style(("sans-serif", 10))
            .draw()
            .map_err(e)?;
        const B: usize = 100;
        cb.draw_series((0..B).map(|k| {
            let (a, b) = (
                vmin + span * k as f64 / B as f64,
                vmin + span * (k + 1) as f64 / B as f64,
            );
            let t = ((0.5 * (a + b) - vmin) / span).sqrt();
            Rectangle::new([(0.0, a), (1.0, b)], colour_map(t).filled())
        }))
        .map_err(e)?;
        root.present().map_err(e)?;
    }
    Ok(svg)
}

/// Grouped bars: per index `i` (1-based on the x axis) one bar per group, coloured by group,
/// rising from `y0`; a legend of the groups. `headroom` extends the y axis above the tallest bar
/// (room for the legend).
struct Bars<'a> {
    title: &'a str,
    note: &'a str,
    x_desc: &'a str,
    y_desc: &'a str,
    y0: f64,
    headroom: f64,
    y_decimals: usize,
}

fn grouped_bars(b: &Bars<'_>, groups: &[(String, Vec<f64>)]) -> Result<String, String> {
    let n = groups.iter().map(|g| g.1.len()).max().unwrap_or(0).max(1);
    let top = groups
        .iter()
        .flat_map(|g| g.1.iter())
        .fold(b.y0, |a, v| a.max(*v));
    let top = top + b.headroom * (top - b.y0).max(1e-9);
    let mut svg = String::new();
    {
        let root = SVGBackend::with_string(&mut svg, (640, 400)).into_drawing_area();
        let body = frame(&root, b.title, b.note)?;
        let mut chart = ChartBuilder::on(&body)
            .margin(10)
            .x_label_area_size(40)
            .y_label_area_size(55)
            .build_cartesian_2d(0.5..n as f64 + 0.5, b.y0..top)
            .map_err(e)?;
        let decimals = b.y_decimals;
        chart
            .configure_mesh()
            .disable_x_mesh()
            .x_labels(n)
            .x_label_formatter(&|v| format!("{}", v.round() as i64))
            .x_desc(b.x_desc)
            .y_desc(b.y_desc)
            .y_label_formatter(&|v| format!("{v:.decimals$}"))
            .label_style(("sans-serif", 11))
            .draw()
            .map_err(e)?;
        let bw = 0.8 / groups.len().max(1) as f64;
        for (g, (name, vals)) in groups.iter().enumerate() {
            let c = SET_COLOURS[g % SET_COLOURS.len()];
            chart
                .draw_series(vals.iter().enumerate().map(|(i, v)| {
                    let x = i as f64 + 1.0 - 0.4 + g as f64 * bw;
                    Rectangle::new([(x, b.y0), (x + bw * 0.92, *v)], c.filled())
                }))
                .map_err(e)?
                .label(name.clone())
                .legend(move |(x, y)| Rectangle::new([(x, y - 5), (x + 12, y + 5)], c.filled()));
        }
        legend(&mut chart, SeriesLabelPosition::UpperRight)?;
        root.present().map_err(e)?;
    }
    Ok(svg)
}

/// The singular values of one or more PCA fits, grouped bars per component.
pub fn singular_values(fits: &[(String, Vec<f64>)]) -> Result<String, String> {
    grouped_bars(
        &Bars {
            title: "PCA singular values (midpoint centring)",
            note: "One bar per principal component of each fit: how much of the postures' \
                   spread (degrees) each synergy carries (Xu et al., Fig. 3a).",
            x_desc: X_AXIS_COMPONENT,
            y_desc: Y_AXIS_SINGULAR,
            y0: 0.0,
            headroom: 0.08,
            y_decimals: 0,
        },
        fits,
    )
}

/// One PCA fit's actuation zone: the inputs `(z1, z2)` whose decoded posture lies within every
/// joint limit of `hand`, and each posture's plain encoding and its limit-constrained one.
pub struct Zone {
    pub name: String,
    /// The half-width of the square the zone was sampled on (rad).
    pub range: f64,
    /// The zone as rows of cells: per run of consecutive inside cells, `[x_from, x_to, y]` of the
    /// run's first and last cell centres; and the cell size.
    pub runs: Vec<[f64; 3]>,
    pub cell: f64,
    /// Per posture: its label, its plain encoding and its encoding within the limits (Eq. 19).
    pub postures: Vec<(String, [f64; 2], Option<[f64; 2]>)>,
}

impl Zone {
    /// Samples the zone of `src` on a 120 × 120 grid over a square 1.4 × the postures' spread.
    pub fn sample(
        name: &str,
        src: &mut dyn SynergySource,
        hand: &dyn HandKinematics,
        set: &PostureSet,
    ) -> Self {
        let d = set.postures.nrows();
        let limits: Vec<[f64; 2]> = hand.actuators().iter().map(|a| a.limits).collect();
        let names = posture_names(set);
        let mut postures = Vec::new();
        for n in 0..set.len() {
            let q: Vec<f64> = (0..d).map(|r| set.postures[(r, n)]).collect();
            let mut z = vec![0.0; src.synergy_dim()];
            if src.encode(&q, &mut z).is_err() || z.len() < 2 {
                continue;
            }
            let mut zc = vec![0.0; src.synergy_dim()];
            let within = src
                .encode_within_limits(&q, &limits, &mut zc)
                .ok()
                .map(|_| [zc[0], zc[1]]);
            postures.push((names[n].clone(), [z[0], z[1]], within));
        }
        let range = postures
            .iter()
            .flat_map(|p| p.1.iter().chain(p.2.iter().flatten()))
            .fold(0.0f64, |a, v| a.max(v.abs()))
            * 1.4
            + 1e-6;
        const G: usize = 120;
        let cell = 2.0 * range / G as f64;
        let mut q = vec![0.0; d];
        let mut zz = vec![0.0; src.synergy_dim()];
        let mut runs: Vec<[f64; 3]> = Vec::new();
        for j in 0..G {
            let mut open = false;
            for i in 0..G {
                let z = [
                    -range + (i as f64 + 0.5) * cell,
                    -range + (j as f64 + 0.5) * cell,
                ];
                let mut full = vec![0.0; src.synergy_dim()];
                full[..2].copy_from_slice(&z);
                if src.decode(&full, &mut zz, &mut q).is_err() {
                    continue;
                }
                let inside = q.iter().zip(&limits).all(|(v, l)| *v >= l[0] && *v <= l[1]);
                match (inside, open) {
                    (true, true) => runs.last_mut().expect("an open run")[1] = z[0],
                    (true, false) => runs.push([z[0], z[0], z[1]]),
                    _ => {}
                }
                open = inside;
            }
        }
        Self {
            name: name.to_string(),
            range,
            runs,
            cell,
            postures,
        }
    }
}

/// The square `[-r, r]²` of the first two synergy inputs, its axes drawn.
fn synergy_plane<'a, 'b>(
    body: &'a Area<'b>,
    r: f64,
) -> Result<ChartContext<'a, SVGBackend<'b>, Plane>, String> {
    let mut chart = ChartBuilder::on(body)
        .margin(10)
        .x_label_area_size(40)
        .y_label_area_size(50)
        .build_cartesian_2d(-r..r, -r..r)
        .map_err(e)?;
    chart
        .configure_mesh()
        .x_desc(X_AXIS_SYNERGY)
        .y_desc(Y_AXIS_SYNERGY)
        .light_line_style(WHITE.mix(0.0))
        .label_style(("sans-serif", 11))
        .draw()
        .map_err(e)?;
    Ok(chart)
}

/// One fit's actuation zone with its postures: red, the plain encoding; green rings, the
/// limit-constrained encoding (Eq. 19) where it differs, joined to the plain one.
pub fn actuation_zone(zone: &Zone, title: &str) -> Result<String, String> {
    let r = zone.range;
    let mut svg = String::new();
    {
        let root = SVGBackend::with_string(&mut svg, (600, 640)).into_drawing_area();
        let body = frame(
            &root,
            title,
            "Blue: the synergy inputs whose posture is within every joint limit (the actuation \
             zone, Xu et al. Fig. 3b). Red: each posture's plain encoding; green ring: its \
             encoding within the limits (Eq. 19) where that differs, joined by a line.",
        )?;
        let mut chart = synergy_plane(&body, r)?;
        let h = zone.cell / 2.0;
        let blue = RGBColor(190, 210, 235);
        chart
            .draw_series(
                zone.runs.iter().map(|[a, b, y]| {
                    Rectangle::new([(a - h, y - h), (b + h, y + h)], blue.filled())
                }),
            )
            .map_err(e)?
            .label("actuation zone")
            .legend(move |(x, y)| Rectangle::new([(x, y - 5), (x + 12, y + 5)], blue.filled()));
        let green = RGBColor(20, 140, 60);
        let moved: Vec<_> = zone
            .postures
            .iter()
            .filter_map(|(_, z, w)| {
                w.filter(|w| (w[0] - z[0]).hypot(w[1] - z[1]) > 1e-9)
                    .map(|w| (*z, w))
            })
            .collect();
        chart
            .draw_series(moved.iter().map(|(z, w)| {
                PathElement::new(vec![(z[0], z[1]), (w[0], w[1])], green.stroke_width(1))
            }))
            .map_err(e)?;
        chart
            .draw_series(
                moved
                    .iter()
                    .map(|(_, w)| Circle::new((w[0], w[1]), 5, green.stroke_width(2))),
            )
            .map_err(e)?
            .label("within the limits (Eq. 19)")
            .legend(move |(x, y)| Circle::new((x + 8, y), 5, green.stroke_width(2)));
        let pts: Vec<(f64, f64)> = zone.postures.iter().map(|p| (p.1[0], p.1[1])).collect();
        let labels: Vec<String> = zone.postures.iter().map(|p| p.0.clone()).collect();
        mark_postures(
            &mut chart,
            &pts,
            &labels,
            "postures, plain encoding",
            RGBColor(150, 0, 0),
        )?;
        legend(&mut chart, SeriesLabelPosition::UpperLeft)?;
        root.present().map_err(e)?;
    }
    Ok(svg)
}

/// Several fits' actuation zones overlaid, each in its own synergy plane (as Xu et al.
/// Fig. 3b overlays the three sets'), translucent, with a legend.
pub fn actuation_zones(zones: &[Zone]) -> Result<String, String> {
    let r = zones.iter().map(|z| z.range).fold(0.0, f64::max).max(1e-6);
    let mut svg = String::new();
    {
        let root = SVGBackend::with_string(&mut svg, (600, 640)).into_drawing_area();
        let body = frame(
            &root,
            "PCA actuation zones of the three fits, overlaid",
            "Each colour: the inputs of one fit (its own first two synergies) whose posture is \
             within every joint limit; the more sets a fit is trained on, the wider its zone \
             (Xu et al. Fig. 3b).",
        )?;
        let mut chart = synergy_plane(&body, r)?;
        for (k, z) in zones.iter().enumerate() {
            let c = SET_COLOURS[k % SET_COLOURS.len()];
            let h = z.cell / 2.0;
            chart
                .draw_series(z.runs.iter().map(|[a, b, y]| {
                    Rectangle::new([(a - h, y - h), (b + h, y + h)], c.mix(0.3).filled())
                }))
                .map_err(e)?
                .label(z.name.clone())
                .legend(move |(x, y)| {
                    Rectangle::new([(x, y - 5), (x + 12, y + 5)], c.mix(0.5).filled())
                });
        }
        legend(&mut chart, SeriesLabelPosition::UpperLeft)?;
        root.present().map_err(e)?;
    }
    Ok(svg)
}

/// The fidelity report's angle between the asked and the achieved sphere-centre velocity
/// (HANDS.DVI §4.1) over each trajectory's time, one panel per trajectory, one line per config.
pub fn fidelity_angles(
    reports: &[(String, synhand_virtual_sphere::fidelity::FidelityReport)],
) -> Result<String, String> {
    let trajectories: Vec<String> = reports
        .first()
        .map(|r| {
            r.1.trajectories
                .iter()
                .map(|t| t.trajectory.clone())
                .collect()
        })
        .unwrap_or_default();
    let panels = trajectories.len().max(1);
    let mut svg = String::new();
    {
        let root =
            SVGBackend::with_string(&mut svg, (700, 120 + 200 * panels as u32)).into_drawing_area();
        let body = frame(
            &root,
            "Virtual-sphere fidelity: velocity angle over time",
            "Per step, the angle between the sphere-centre velocity the mapping was asked for              (the human sphere's, scaled by k_sc) and the one the robot's fingertips achieve              (HANDS.DVI §4.1); one panel per trajectory, one line per config. Steps where the              asked centre velocity is negligible are left out.",
        )?;
        let rows = body.split_evenly((panels, 1));
        for (k, (area, name)) in rows.iter().zip(&trajectories).enumerate() {
            let series: Vec<(&str, &Vec<(f64, f64)>)> = reports
                .iter()
                .filter_map(|(c, r)| {
                    r.trajectories
                        .iter()
                        .find(|t| &t.trajectory == name)
                        .map(|t| (c.as_str(), &t.linear_velocity_angle_series))
                })
                .collect();
            let tmax = series
                .iter()
                .flat_map(|s| s.1.iter().map(|p| p.0))
                .fold(1e-3, f64::max);
            let amax = series
                .iter()
                .flat_map(|s| s.1.iter().map(|p| p.1))
                .fold(1.0, f64::max)
                * 1.1;
            let mut chart = ChartBuilder::on(area)
                .caption(name, ("sans-serif", 13))
                .margin(6)
                .x_label_area_size(34)
                .y_label_area_size(55)
                .build_cartesian_2d(0.0..tmax, 0.0..amax)
                .map_err(e)?;
            chart
                .configure_mesh()
                .x_desc(X_AXIS_TIME)
                .y_desc(Y_AXIS_ANGLE)
                .label_style(("sans-serif", 11))
                .draw()
                .map_err(e)?;
            for (j, (config, pts)) in series.iter().enumerate() {
                let c = SET_COLOURS[j % SET_COLOURS.len()];
                let line = chart
                    .draw_series(LineSeries::new(pts.iter().copied(), c.stroke_width(2)))
                    .map_err(e)?;
                if k == 0 {
                    line.label(config.to_string()).legend(move |(x, y)| {
                        PathElement::new(vec![(x, y), (x + 16, y)], c.stroke_width(2))
                    });
                }
            }
            if k == 0 {
                legend(&mut chart, SeriesLabelPosition::UpperRight)?;
            }
        }
        root.present().map_err(e)?;
    }
    Ok(svg)
}

/// The identified EMG-to-posture model's correlation between predicted and measured outputs,
/// per output, on the training and the held-out trials (Jarque-Bou et al., Fig. 4).
pub fn output_correlations(train: &[f64], test: &[f64], title: &str) -> Result<String, String> {
    let lo = train
        .iter()
        .chain(test)
        .copied()
        .fold(1.0f64, f64::min)
        .min(0.9);
    grouped_bars(
        &Bars {
            title,
            note: "Per output of the identified model (a synergy coordinate of the posture): \
                   the correlation between the predicted and the measured trajectory over the \
                   training trials and over the held-out ones.",
            x_desc: X_AXIS_OUTPUT,
            y_desc: Y_AXIS_CORRELATION,
            y0: (lo * 20.0).floor() / 20.0,
            headroom: 0.3,
            y_decimals: 3,
        },
        &[
            ("training trials".to_string(), train.to_vec()),
            ("held-out trials".to_string(), test.to_vec()),
        ],
    )
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn labels_of_close_points_do_not_overlap() {
        let pts = [(100, 100), (102, 101), (101, 99)];
        let labels = ["P6".to_string(), "P10".to_string(), "P1".to_string()];
        let off = place_labels(&pts, &labels);
        let boxes: Vec<[i32; 4]> = pts
            .iter()
            .zip(&off)
            .zip(&labels)
            .map(|((p, o), l)| {
                let w = 6 * l.len() as i32 + 2;
                [p.0 + o.0, p.1 + o.1, p.0 + o.0 + w, p.1 + o.1 + 11]
            })
            .collect();
        for i in 0..3 {
            for j in 0..i {
                let (a, b) = (boxes[i], boxes[j]);
                assert!(
                    !(a[0] < b[2] && b[0] < a[2] && a[1] < b[3] && b[1] < a[3]),
                    "{a:?} {b:?}"
                );
            }
        }
    }

    #[test]
    fn a_long_title_wraps() {
        let w = wrap(
            "PCA actuation zone, sets 1+2+3 (midpoint centring) on the Xu hand",
            30,
        );
        assert!(w.len() > 1 && w.iter().all(|l| l.len() <= 30), "{w:?}");
    }
}
