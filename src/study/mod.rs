//! Studies of the renderer: how its error falls with time, against a reference image or an
//! exact one. They only run plain renders (through [`crate::dist`]) and compare images; the
//! kernel, the integrators and the transports know nothing of them.
//!
//! - [`convergence`] renders a frame at growing sample counts and measures each image;
//! - [`reference`] is the error of a render against a reference, and of a pair of renders;
//! - [`analytic`] computes the closed-form images of the analytic scenes;
//! - [`plot`] draws a study's error against time as SVG.
pub mod analytic;
pub mod convergence;
pub mod plot;
pub mod reference;
