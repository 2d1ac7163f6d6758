//! # synhand-muscle
//!
//! The learning-free muscle model of D. Flavigné and V. Perdereau, "A Learning-free Method for
//! Anthropomorphic Grasping" (§III):
//!
//! - [`primary`]: the first level, the 22 × 29 primary synergy matrix from muscle activations to
//!   the DoFs of a human-like hand (Table I), its coefficients solved by linear programming from
//!   an editable constraint file, with a report of the constraints that bind.
//!
//! - [`secondary`]: the second level, five grasp parameters in [0, 1] → 29 activations
//!   (Eq. 5–7), the `f_i(P)` in a data file.
//!
//! Still to come (issue 5): the `muscle` synergy source, the Feix taxonomy grasp database,
//! contact-stopping execution and the Shadow remap.

pub mod primary;
pub mod secondary;

pub use primary::{PrimaryConstraints, PrimaryError, PrimarySolution};
pub use secondary::{check_parameters, ParameterError, SecondLevel, PARAMETERS};
