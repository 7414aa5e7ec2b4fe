//! The glTF loader's robustness tests, one binary (the peak-memory test,
//! `tests/memory.rs`, keeps its own: it counts every allocation of its
//! process):
//! - `files`: files that are wrong in one way each (the GLB BIN chunk,
//!   accessors, parser panics, files without scenes, links and FIFOs, the
//!   effects sidecar, the suggested radius);
//! - `colors`: material colours, vertex colours, readable names;
//! - `corpus`: every glTF 2.0 file of Debian's `assimp-testmodels` against
//!   its expected outcome;
//! - `meshes`: STL, OBJ and PLY files and folders, and assimp-testmodels' ones;
//! - `props`: generated documents, valid by construction, then mutated one
//!   field at a time.

mod colors;
mod corpus;
mod files;
mod meshes;
mod props;
mod support;
