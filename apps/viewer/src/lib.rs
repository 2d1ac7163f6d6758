//! # synhand-viewer
//!
//! `synhand view <config>`: a local web page that shows a config's source hand and target hand
//! side by side in 3-D (three.js, vendored in `assets/vendor/three`, embedded in the binary), with
//! one slider per input component. Every slider move steps the config's real [`Pipeline`] in
//! this process; the page shows the resulting joint values and which the pipeline clamped.
//!
//! - [`Session`]: the pipeline and everything the page can ask of it (inputs, grasps from the
//!   source's [`GraspLibrary`], a grasp program's playback), answered as JSON messages.
//! - [`geometry`]: what is drawn of a hand at a posture: links as capsules from the collision
//!   geometry, the skeleton, reference points, the virtual spheres where the mapping computes
//!   them, contacts with the config's object and their friction cones.
//! - [`server`]: the HTTP server for the page and its assets, and the WebSocket the page talks
//!   to the session over.
//!
//! The protocol (JSON text frames), page to server: `{"type": "input", "values": [...]}`,
//! `{"type": "grasp", "name": "..."}`, `{"type": "reset"}`, `{"type": "frame", "index": i}`
//! (a sample of the program's playback). Server to page: one `scene` message on connect, then one
//! `state` message per request (or an `error` message naming what was wrong; nothing is stepped
//! then).

pub mod geometry;
pub mod server;
mod session;

pub use session::{Session, SessionOptions, RAMP_STEPS};
