//! What people look at: pictures of rollouts and learning curves
//! ([`plot`], SVG or PNG), the animated replay of ball-in-a-cup rollouts
//! ([`animation`], one self-contained HTML page), and everything
//! `host-trainer demo` writes ([`artifacts`]).
//!
//! Nothing here computes a result: it draws and writes what the experiments
//! and the pipeline computed. The figures share [`figure`] (files, fonts,
//! colours, legends) and [`axis`] (linear or log by the data, readable
//! ticks); [`curves`], [`trajectories`] and [`signals`] are one kind of
//! figure each, [`names`] what they call things.

pub mod animation;
pub mod artifacts;
pub mod axis;
pub mod curves;
pub mod figure;
pub mod names;
pub mod plot;
pub mod scene;
pub mod signals;
pub mod trajectories;

pub use figure::PlotError;
