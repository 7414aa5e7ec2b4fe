//! sao-vertex-ao's integration tests in one binary (one shared device, one
//! link): analytic cases, bad input, CPU against GPU, the hierarchy, shaders.

mod analytic;
mod bad_input;
#[path = "../common/mod.rs"]
mod common;
mod gpu;
mod hierarchy;
mod shader;
