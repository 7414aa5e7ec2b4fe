//! sao-graph's integration tests in one binary (one shared device, one
//! link): the plan, the effects, the GPU node graph, SH lighting, shaders.

#[path = "../common/mod.rs"]
mod common;
mod effects;
mod gpu;
mod plan;
mod sh;
mod shaders;
