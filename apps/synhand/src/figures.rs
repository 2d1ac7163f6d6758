//! `synhand synergy-figures`: the pictures of the PCA and GPLVM synergies (Xu et al., Fig. 3–4)
//! as SVG: the GPLVM latent space with the predictive variance (Eq. 16) as grey scale and the
//! postures marked; the PCA singular values (Fig. 3a); the PCA actuation zone in the synergy
//! plane (the inputs whose posture stays within the joint limits, Fig. 3b) with the postures.

use std::fmt::Write;
use synhand_core::{HandKinematics, PostureSet, SynergySource};

fn header(w: f64, h: f64, title: &str) -> String {
    let mut o = String::new();
    let _ = writeln!(
        o,
        r#"<svg xmlns="http://www.w3.org/2000/svg" width="{w}" height="{h}" viewBox="0 0 {w} {h}" font-family="sans-serif">"#
    );
    let _ = writeln!(
        o,
        r##"<rect width="{w}" height="{h}" fill="white"/><text x="10" y="20" font-size="14" fill="#222">{title}</text>"##
    );
    o
}

fn marks(o: &mut String, pts: &[(f64, f64)], labels: &[String]) {
    for ((x, y), l) in pts.iter().zip(labels) {
        let _ = writeln!(
            o,
            r##"<circle cx="{x:.1}" cy="{y:.1}" r="4" fill="#d33" stroke="white"/><text x="{:.1}" y="{:.1}" font-size="10" fill="#a00">{l}</text>"##,
            x + 5.0,
            y - 4.0
        );
    }
}

/// The latent space of a GPLVM source with the variance as grey scale (dark = confident).
pub fn latent_space(src: &synhand_gplvm::GplvmSource, labels: &[String], title: &str) -> String {
    let pts = src.original_latent();
    let all = &src.model().latent;
    let (mut x0, mut x1, mut y0, mut y1) = (
        f64::INFINITY,
        f64::NEG_INFINITY,
        f64::INFINITY,
        f64::NEG_INFINITY,
    );
    for p in all {
        x0 = x0.min(p[0]);
        x1 = x1.max(p[0]);
        y0 = y0.min(p[1]);
        y1 = y1.max(p[1]);
    }
    let (mx, my) = (0.2 * (x1 - x0).max(1e-6), 0.2 * (y1 - y0).max(1e-6));
    let (x0, x1, y0, y1) = (x0 - mx, x1 + mx, y0 - my, y1 + my);
    let (w, h, m, g) = (480.0, 480.0, 30.0, 60);
    let mut o = header(w + 2.0 * m, h + 2.0 * m, title);
    let mut vars = vec![0.0; g * g];
    for i in 0..g {
        for j in 0..g {
            let z = [
                x0 + (i as f64 + 0.5) / g as f64 * (x1 - x0),
                y1 - (j as f64 + 0.5) / g as f64 * (y1 - y0),
            ];
            vars[j * g + i] = src.variance(&z);
        }
    }
    let (vmin, vmax) = vars
        .iter()
        .fold((f64::INFINITY, 0.0f64), |(a, b), v| (a.min(*v), b.max(*v)));
    let cell = w / g as f64;
    for j in 0..g {
        for i in 0..g {
            let t = if vmax > vmin {
                (vars[j * g + i] - vmin) / (vmax - vmin)
            } else {
                0.0
            };
            let c = (40.0 + 215.0 * t.sqrt()) as u8;
            let _ = writeln!(
                o,
                r#"<rect x="{:.2}" y="{:.2}" width="{:.2}" height="{:.2}" fill="rgb({c},{c},{c})"/>"#,
                m + i as f64 * cell,
                m + j as f64 * cell,
                cell + 0.3,
                cell + 0.3
            );
        }
    }
    let to_px = |p: &[f64]| {
        (
            m + (p[0] - x0) / (x1 - x0) * w,
            m + (y1 - p[1]) / (y1 - y0) * h,
        )
    };
    for p in &all[pts.len()..] {
        let (x, y) = to_px(p);
        let _ = writeln!(
            o,
            r##"<circle cx="{x:.1}" cy="{y:.1}" r="1.5" fill="#6af"/>"##
        );
    }
    let px: Vec<(f64, f64)> = pts.iter().map(|p| to_px(p)).collect();
    marks(&mut o, &px, labels);
    let _ = writeln!(
        o,
        r##"<text x="{m}" y="{:.1}" font-size="10" fill="#555">grey: predictive variance (Eq. 16), dark = low; blue dots: interpolants (Eq. 20)</text>"##,
        h + 2.0 * m - 8.0
    );
    o.push_str("</svg>\n");
    o
}

/// Bars of the singular values of one or more PCA fits.
pub fn singular_values(fits: &[(String, Vec<f64>)]) -> String {
    let (w, h, m) = (560.0, 320.0, 40.0);
    let mut o = header(w, h, "PCA singular values (midpoint centring), degrees");
    let smax = fits
        .iter()
        .flat_map(|f| f.1.iter())
        .fold(0.0f64, |a, v| a.max(*v))
        .max(1e-9);
    let n = fits.iter().map(|f| f.1.len()).max().unwrap_or(0);
    let colors = ["#357", "#a63", "#3a6"];
    let bw = (w - 2.0 * m) / (n.max(1) as f64) / (fits.len().max(1) as f64 + 0.5);
    for (k, (name, sv)) in fits.iter().enumerate() {
        for (i, v) in sv.iter().enumerate() {
            let bh = v / smax * (h - 2.0 * m - 20.0);
            let x = m + (i as f64 * (fits.len() as f64 + 0.5) + k as f64) * bw;
            let _ = writeln!(
                o,
                r#"<rect x="{x:.1}" y="{:.1}" width="{:.1}" height="{bh:.1}" fill="{}"/>"#,
                h - m - bh,
                bw * 0.9,
                colors[k % 3]
            );
        }
        let ly = 32.0 + 14.0 * k as f64;
        let _ = writeln!(
            o,
            r#"<rect x="{:.1}" y="{ly:.1}" width="10" height="10" fill="{}"/><text x="{:.1}" y="{:.1}" font-size="11">{name}</text>"#,
            w - 180.0,
            colors[k % 3],
            w - 165.0,
            ly + 9.0
        );
    }
    for i in 0..n {
        let _ = writeln!(
            o,
            r##"<text x="{:.1}" y="{:.1}" font-size="9" fill="#555">{}</text>"##,
            m + (i as f64 * (fits.len() as f64 + 0.5) + 0.5) * bw,
            h - m + 12.0,
            i + 1
        );
    }
    let _ = writeln!(
        o,
        r##"<text x="4" y="{:.1}" font-size="9" fill="#555">{smax:.0}</text>"##,
        m + 24.0
    );
    o.push_str("</svg>\n");
    o
}

/// The actuation zone of a PCA source in its synergy plane: grid cells whose decoded posture
/// lies within `hand`'s limits, with the postures' encoded inputs marked.
pub fn actuation_zone(
    src: &mut dyn SynergySource,
    hand: &dyn HandKinematics,
    set: &PostureSet,
    title: &str,
) -> String {
    let d = set.postures.nrows();
    let mut zs = Vec::new();
    for n in 0..set.len() {
        let q: Vec<f64> = (0..d).map(|r| set.postures[(r, n)]).collect();
        let mut z = vec![0.0; src.synergy_dim()];
        if src.encode(&q, &mut z).is_ok() {
            zs.push(z);
        }
    }
    let r = zs
        .iter()
        .flat_map(|z| z.iter().take(2))
        .fold(0.0f64, |a, v| a.max(v.abs()))
        * 1.4
        + 1e-6;
    let (w, h, m, g) = (480.0, 480.0, 30.0, 120);
    let mut o = header(w + 2.0 * m, h + 2.0 * m, title);
    let cell = w / g as f64;
    let mut q = vec![0.0; d];
    let mut zz = vec![0.0; src.synergy_dim()];
    for j in 0..g {
        for i in 0..g {
            let z = [
                -r + (i as f64 + 0.5) / g as f64 * 2.0 * r,
                r - (j as f64 + 0.5) / g as f64 * 2.0 * r,
            ];
            if src.decode(&z, &mut zz, &mut q).is_err() {
                continue;
            }
            let inside = q
                .iter()
                .zip(hand.actuators())
                .all(|(v, a)| *v >= a.limits[0] && *v <= a.limits[1]);
            let c = if inside { "#cde" } else { "#fff" };
            let _ = writeln!(
                o,
                r#"<rect x="{:.2}" y="{:.2}" width="{:.2}" height="{:.2}" fill="{c}"/>"#,
                m + i as f64 * cell,
                m + j as f64 * cell,
                cell + 0.3,
                cell + 0.3
            );
        }
    }
    let _ = writeln!(
        o,
        r##"<line x1="{m}" y1="{:.1}" x2="{:.1}" y2="{:.1}" stroke="#999"/><line x1="{:.1}" y1="{m}" x2="{:.1}" y2="{:.1}" stroke="#999"/>"##,
        m + h / 2.0,
        m + w,
        m + h / 2.0,
        m + w / 2.0,
        m + w / 2.0,
        m + h
    );
    let px: Vec<(f64, f64)> = zs
        .iter()
        .map(|z| {
            (
                m + (z[0] + r) / (2.0 * r) * w,
                m + (r - z[1]) / (2.0 * r) * h,
            )
        })
        .collect();
    marks(&mut o, &px, &set.labels);
    let _ = writeln!(
        o,
        r##"<text x="{m}" y="{:.1}" font-size="10" fill="#555">blue: synergy inputs (q1 right, q2 up, rad) whose posture is within every joint limit (the actuation zone); range ±{r:.2}</text>"##,
        h + 2.0 * m - 8.0
    );
    o.push_str("</svg>\n");
    o
}
