//! # synhand-muscle
//!
//! The learning-free muscle model of D. Flavigné and V. Perdereau, "A Learning-free Method for
//! Anthropomorphic Grasping" (§III):
//!
//! - [`primary`]: the first level, the 22 × 29 primary synergy matrix from muscle activations to
//!   the DoFs of a human-like hand (Table I), its coefficients solved by linear programming from
//!   an editable constraint file, with a report of the constraints that bind.
//!
//! Still to come (issue 5): the second level (five grasp parameters → 29 activations, Eq. 5–7),
//! the Feix taxonomy grasp database, contact-stopping execution and the Shadow remap.

pub mod primary;

pub use primary::{PrimaryConstraints, PrimaryError, PrimarySolution};
