//! What people look at: pictures of rollouts and learning curves
//! ([`plot`], SVG or PNG), the animated replay of ball-in-a-cup rollouts
//! ([`animation`], one self-contained HTML page), and everything
//! `host-trainer demo` writes ([`artifacts`]).
//!
//! Nothing here computes a result: it draws and writes what the experiments
//! and the pipeline computed.

pub mod animation;
pub mod artifacts;
pub mod plot;

pub use plot::PlotError;
