//! The benchmark harness behind the workspace's benches, examples and
//! tests: what accuracy costs in time, against the ray-traced truth.
//!
//! Data flows one way (a test, `tests/layers.rs`, parses the `crate::`
//! paths of every module and fails on a circle):
//! - [`config`], [`stats`], [`scenes`], [`timer`], [`images`], [`converged`]: depend on no
//!   other module here;
//! - [`frames`]: frames back to back, timed by timestamps (reads [`scenes`]);
//! - [`results`]: what was measured, its labels and frontier (reads
//!   [`config`]);
//! - [`sweep`], [`vertex_ao`], [`calibrate`]: run cases and return results;
//! - [`plots`], then [`report`]: read results and write files.
//!
//! The headless device and readback are sao-testkit's ([`Gpu`]).

pub mod calibrate;
pub mod config;
pub mod converged;
pub mod frames;
pub mod images;
pub mod plots;
pub mod report;
pub mod results;
pub mod scenes;
pub mod stats;
pub mod sweep;
pub mod timer;
pub mod vertex_ao;

pub use sao_testkit::{Gpu, NO_ADAPTER_HELP};
