//! The objects and grasp types of Ficuciello et al. §2.3 and §3.2: spheres and 20 cm cylinders of
//! 2 to 9.3 cm diameter, each grasped in power and in precision. Everything in metres.

use serde::{Deserialize, Serialize};

/// Every cylinder's height, metres: taller than the palm is wide, so that all the fingers can lie
/// on its side (§2.3).
pub const CYLINDER_HEIGHT: f64 = 0.20;
/// The smallest and largest training diameters, metres (§2.3).
pub const DIAMETER_RANGE: [f64; 2] = [0.020, 0.093];
/// Objects of each shape in the training set (§2.3).
pub const TRAINING_OBJECTS_PER_SHAPE: usize = 12;

/// An object's shape.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum ObjectShape {
    Sphere,
    Cylinder,
}

/// The task: the network's binary input (1 = precision, 0 = power; §2.3).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum GraspType {
    Power,
    Precision,
}

impl GraspType {
    /// The network's flag: 1 for precision, 0 for power.
    pub fn flag(self) -> f64 {
        match self {
            GraspType::Power => 0.0,
            GraspType::Precision => 1.0,
        }
    }
}

/// One grasp to generate or predict: an object and a task.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct GraspSpec {
    pub shape: ObjectShape,
    /// Metres.
    pub diameter: f64,
    pub grasp: GraspType,
}

impl GraspSpec {
    pub fn new(shape: ObjectShape, diameter: f64, grasp: GraspType) -> Self {
        Self {
            shape,
            diameter,
            grasp,
        }
    }

    /// The object's height, metres: a sphere's is its diameter, a cylinder's [`CYLINDER_HEIGHT`].
    pub fn height(&self) -> f64 {
        match self.shape {
            ObjectShape::Sphere => self.diameter,
            ObjectShape::Cylinder => CYLINDER_HEIGHT,
        }
    }

    /// The network's input: diameter (m), height (m), precision flag.
    pub fn features(&self) -> [f64; 3] {
        [self.diameter, self.height(), self.grasp.flag()]
    }

    /// A label such as `sphere-4.32cm-precision`.
    pub fn label(&self) -> String {
        let s = match self.shape {
            ObjectShape::Sphere => "sphere",
            ObjectShape::Cylinder => "cylinder",
        };
        let g = match self.grasp {
            GraspType::Power => "power",
            GraspType::Precision => "precision",
        };
        format!("{s}-{:.2}cm-{g}", self.diameter * 100.0)
    }
}

/// `n` diameters evenly spaced over [`DIAMETER_RANGE`].
pub fn diameters(n: usize) -> Vec<f64> {
    let [a, b] = DIAMETER_RANGE;
    (0..n)
        .map(|k| a + (b - a) * k as f64 / (n.max(2) - 1) as f64)
        .collect()
}

fn both_tasks(shapes: &[(ObjectShape, f64)]) -> Vec<GraspSpec> {
    let mut out = Vec::with_capacity(2 * shapes.len());
    for &(s, d) in shapes {
        for g in [GraspType::Power, GraspType::Precision] {
            out.push(GraspSpec::new(s, d, g));
        }
    }
    out
}

/// The training set of §2.3: 12 spheres and 12 cylinders, 2 to 9.3 cm evenly spaced, each in
/// power and precision (48 grasps).
pub fn training_set() -> Vec<GraspSpec> {
    let d = diameters(TRAINING_OBJECTS_PER_SHAPE);
    let objects: Vec<(ObjectShape, f64)> = [ObjectShape::Sphere, ObjectShape::Cylinder]
        .iter()
        .flat_map(|&s| d.iter().map(move |&d| (s, d)))
        .collect();
    both_tasks(&objects)
}

/// The held-out objects of §3.2: two spheres and two cylinders of intermediate size, each in power
/// and precision (8 grasps). Their diameters lie midway between neighbouring training diameters
/// (the 3rd–4th and 8th–9th for spheres, the 4th–5th and 9th–10th for cylinders), so none is in
/// the training set.
pub fn held_out_set() -> Vec<GraspSpec> {
    let d = diameters(TRAINING_OBJECTS_PER_SHAPE);
    let mid = |k: usize| 0.5 * (d[k] + d[k + 1]);
    both_tasks(&[
        (ObjectShape::Sphere, mid(2)),
        (ObjectShape::Sphere, mid(7)),
        (ObjectShape::Cylinder, mid(3)),
        (ObjectShape::Cylinder, mid(8)),
    ])
}

/// The 36 postures the synergy subspace is computed from (§2.2 used 36 mapped human grasps; we
/// generate them): 9 spheres and 9 cylinders, 2 to 9.3 cm evenly spaced, each in power and
/// precision. Only the two end sizes coincide with training objects; none is a held-out object.
pub fn synergy_set() -> Vec<GraspSpec> {
    let d = diameters(9);
    let objects: Vec<(ObjectShape, f64)> = [ObjectShape::Sphere, ObjectShape::Cylinder]
        .iter()
        .flat_map(|&s| d.iter().map(move |&d| (s, d)))
        .collect();
    both_tasks(&objects)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_sets_have_the_papers_sizes() {
        let t = training_set();
        assert_eq!(t.len(), 48);
        assert!((t[0].diameter - 0.02).abs() < 1e-12);
        assert!((t[47].diameter - 0.093).abs() < 1e-12);
        assert!(t
            .iter()
            .filter(|s| s.shape == ObjectShape::Cylinder)
            .all(|s| s.height() == 0.2));
        assert!(t
            .iter()
            .filter(|s| s.shape == ObjectShape::Sphere)
            .all(|s| s.height() == s.diameter));
        let h = held_out_set();
        assert_eq!(h.len(), 8);
        for s in &h {
            assert!(t.iter().all(|x| (x.diameter - s.diameter).abs() > 1e-3));
        }
        assert_eq!(synergy_set().len(), 36);
    }
}
