//! The exact minimum enclosing sphere of a point set (Welzl's algorithm, move-to-front variant).

use nalgebra::{Matrix3, Point3, Vector3};

/// A sphere: centre and radius (metres).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Sphere {
    pub center: Point3<f64>,
    pub radius: f64,
}

impl serde::Serialize for Sphere {
    fn serialize<S: serde::Serializer>(&self, s: S) -> Result<S::Ok, S::Error> {
        use serde::ser::SerializeStruct;
        let mut st = s.serialize_struct("Sphere", 2)?;
        st.serialize_field("center", &[self.center.x, self.center.y, self.center.z])?;
        st.serialize_field("radius", &self.radius)?;
        st.end()
    }
}

/// The most points [`min_enclosing_sphere`] takes (it works on the stack).
pub const MAX_POINTS: usize = 64;

const EPS: f64 = 1e-12;

impl Sphere {
    fn contains(&self, p: &Point3<f64>) -> bool {
        (p - self.center).norm() <= self.radius * (1.0 + 1e-12) + EPS
    }
}

/// The smallest sphere with every point of `support` (1 to 4 points) on its surface, or `None`
/// when the points are degenerate for that count (collinear three, coplanar four).
fn sphere_through(support: &[Point3<f64>]) -> Option<Sphere> {
    match support.len() {
        0 => None,
        1 => Some(Sphere {
            center: support[0],
            radius: 0.0,
        }),
        2 => {
            let c = nalgebra::center(&support[0], &support[1]);
            Some(Sphere {
                center: c,
                radius: (support[0] - c).norm(),
            })
        }
        3 => {
            let a = support[1] - support[0];
            let b = support[2] - support[0];
            let axb = a.cross(&b);
            let d = 2.0 * axb.norm_squared();
            if d <= EPS * EPS * a.norm_squared().max(b.norm_squared()).max(1e-300) {
                return None;
            }
            let off = (b * a.norm_squared() - a * b.norm_squared()).cross(&axb) / d;
            let c = support[0] + off;
            Some(Sphere {
                center: c,
                radius: off.norm(),
            })
        }
        4 => {
            let rows: Vec3x3 = [
                support[1] - support[0],
                support[2] - support[0],
                support[3] - support[0],
            ];
            let m = Matrix3::from_rows(&[
                rows[0].transpose(),
                rows[1].transpose(),
                rows[2].transpose(),
            ]) * 2.0;
            let rhs = Vector3::new(
                rows[0].norm_squared(),
                rows[1].norm_squared(),
                rows[2].norm_squared(),
            );
            let scale = rows
                .iter()
                .map(|r| r.norm())
                .fold(0.0, f64::max)
                .max(1e-300);
            if m.determinant().abs() <= 1e-10 * scale.powi(3) {
                return None;
            }
            let off = m.lu().solve(&rhs)?;
            let c = support[0] + off;
            Some(Sphere {
                center: c,
                radius: off.norm(),
            })
        }
        _ => None,
    }
}

type Vec3x3 = [Vector3<f64>; 3];

/// The sphere of the boundary set: through all of `support`, or, when that set is degenerate,
/// the smallest sphere through a subset that contains the rest.
fn boundary_sphere(support: &[Point3<f64>]) -> Sphere {
    if let Some(s) = sphere_through(support) {
        return s;
    }
    // Degenerate support (numerically collinear or coplanar): try the subsets, smallest first.
    let n = support.len();
    let mut best: Option<Sphere> = None;
    for mask in 1u32..(1 << n) - 1 {
        let mut sub = [Point3::origin(); 4];
        let mut k = 0;
        for (i, p) in support.iter().enumerate() {
            if mask & (1 << i) != 0 {
                sub[k] = *p;
                k += 1;
            }
        }
        if let Some(s) = sphere_through(&sub[..k]) {
            if support.iter().all(|p| s.contains(p))
                && best.map(|b| s.radius < b.radius).unwrap_or(true)
            {
                best = Some(s);
            }
        }
    }
    best.unwrap_or(Sphere {
        center: support[0],
        radius: 0.0,
    })
}

/// Welzl's move-to-front recursion: the smallest sphere containing `pts[order[..end]]` with
/// `support` on its boundary.
fn mtf(
    pts: &[Point3<f64>],
    order: &mut [usize],
    end: usize,
    support: &mut [Point3<f64>; 4],
    ns: usize,
) -> Sphere {
    let mut s = if ns == 0 {
        Sphere {
            center: pts[order[0]],
            radius: -1.0,
        }
    } else {
        boundary_sphere(&support[..ns])
    };
    if ns == 4 {
        return s;
    }
    let mut i = 0;
    while i < end {
        let pi = pts[order[i]];
        if s.radius < 0.0 || !s.contains(&pi) {
            support[ns] = pi;
            s = mtf(pts, order, i, support, ns + 1);
            // move to front
            let idx = order[i];
            order.copy_within(0..i, 1);
            order[0] = idx;
        }
        i += 1;
    }
    s
}

/// The exact minimum enclosing sphere of `points` (1 to [`MAX_POINTS`]); allocates nothing.
/// `None` for an empty set or more than [`MAX_POINTS`] points.
pub fn min_enclosing_sphere(points: &[Point3<f64>]) -> Option<Sphere> {
    let n = points.len();
    if n == 0 || n > MAX_POINTS {
        return None;
    }
    let mut order = [0usize; MAX_POINTS];
    for (i, o) in order.iter_mut().enumerate().take(n) {
        *o = i;
    }
    let mut support = [Point3::origin(); 4];
    Some(mtf(points, &mut order[..n], n, &mut support, 0))
}

/// The same sphere, starting from the point order `order` leaves behind: a permutation of
/// `0..points.len()` that the move-to-front recursion updates, so that the last call's support
/// points come first. Along a trajectory the support rarely changes and the recursion then
/// finishes in one pass. The result is exact whatever the order.
pub fn min_enclosing_sphere_ordered(points: &[Point3<f64>], order: &mut [usize]) -> Option<Sphere> {
    let n = points.len();
    if n == 0 || n > MAX_POINTS || order.len() != n {
        return None;
    }
    let mut support = [Point3::origin(); 4];
    Some(mtf(points, order, n, &mut support, 0))
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The exact answer by brute force: the smallest sphere through a subset of ≤ 4 points that
    /// contains all points.
    fn brute(points: &[Point3<f64>]) -> Sphere {
        let n = points.len();
        let mut best: Option<Sphere> = None;
        for mask in 1u32..(1 << n) {
            if mask.count_ones() > 4 {
                continue;
            }
            let sub: Vec<Point3<f64>> = (0..n)
                .filter(|i| mask & (1 << i) != 0)
                .map(|i| points[i])
                .collect();
            if let Some(s) = sphere_through(&sub) {
                if points
                    .iter()
                    .all(|p| (p - s.center).norm() <= s.radius + 1e-9)
                    && best.map(|b| s.radius < b.radius).unwrap_or(true)
                {
                    best = Some(s);
                }
            }
        }
        best.unwrap()
    }

    fn lcg(seed: &mut u64) -> f64 {
        *seed = seed
            .wrapping_mul(6364136223846793005)
            .wrapping_add(1442695040888963407);
        (*seed >> 11) as f64 / (1u64 << 53) as f64 - 0.5
    }

    #[test]
    fn ordered_start_gives_the_same_sphere() {
        let pts: Vec<Point3<f64>> = (0..5)
            .map(|i| {
                let t = i as f64;
                Point3::new((1.3 * t).sin(), (0.7 * t).cos(), 0.2 * t)
            })
            .collect();
        let cold = min_enclosing_sphere(&pts).unwrap();
        let mut order: Vec<usize> = vec![4, 2, 0, 3, 1];
        for _ in 0..3 {
            let warm = min_enclosing_sphere_ordered(&pts, &mut order).unwrap();
            assert!((warm.radius - cold.radius).abs() < 1e-12);
            assert!((warm.center - cold.center).norm() < 1e-12);
            let mut sorted = order.clone();
            sorted.sort();
            assert_eq!(sorted, vec![0, 1, 2, 3, 4], "still a permutation");
        }
    }

    #[test]
    fn welzl_equals_brute_force_on_random_sets() {
        let mut seed = 7u64;
        for trial in 0..300 {
            let n = 1 + trial % 9;
            let pts: Vec<Point3<f64>> = (0..n)
                .map(|_| Point3::new(lcg(&mut seed), lcg(&mut seed), 0.2 * lcg(&mut seed)))
                .collect();
            let w = min_enclosing_sphere(&pts).unwrap();
            let b = brute(&pts);
            assert!(
                (w.radius - b.radius).abs() < 1e-9,
                "trial {trial}: {} vs {}",
                w.radius,
                b.radius
            );
            assert!((w.center - b.center).norm() < 1e-6, "trial {trial}");
            assert!(pts.iter().all(|p| (p - w.center).norm() <= w.radius + 1e-9));
        }
    }

    #[test]
    fn degenerate_sets() {
        // collinear
        let pts = [
            Point3::new(0.0, 0.0, 0.0),
            Point3::new(1.0, 0.0, 0.0),
            Point3::new(3.0, 0.0, 0.0),
        ];
        let s = min_enclosing_sphere(&pts).unwrap();
        assert!((s.radius - 1.5).abs() < 1e-12);
        // four coplanar points on a circle
        let pts = [
            Point3::new(1.0, 0.0, 0.0),
            Point3::new(0.0, 1.0, 0.0),
            Point3::new(-1.0, 0.0, 0.0),
            Point3::new(0.0, -1.0, 0.0),
        ];
        let s = min_enclosing_sphere(&pts).unwrap();
        assert!((s.radius - 1.0).abs() < 1e-12 && s.center.coords.norm() < 1e-12);
        // planar fingertips (the modular hand)
        let pts = [
            Point3::new(0.0, 0.0, -0.07),
            Point3::new(0.05, 0.02, -0.07),
            Point3::new(-0.03, 0.04, -0.07),
        ];
        let s = min_enclosing_sphere(&pts).unwrap();
        assert!(pts
            .iter()
            .all(|p| (p - s.center).norm() <= s.radius + 1e-12));
        assert!(min_enclosing_sphere(&[]).is_none());
    }
}
