//! The second AO method: per-vertex disk AO (`sao_vertex_ao`, Bunnell).
//! [`AoMethod`] is what the view multiplies into the ambient term (SAO,
//! vertex AO or their product); [`VertexAoJobs`] computes vertex AO once per
//! scene on a background thread (the CPU hierarchical sum on rayon) and keeps
//! the last few results, so switching methods or coming back to a scene does
//! not compute it again.

use sao_scene::Scene;
use std::hash::{Hash, Hasher};
use std::sync::Arc;
use std::sync::mpsc::{Receiver, TryRecvError};
use std::time::{Duration, Instant};

/// Scenes with more vertices than this get one pass instead of two: a pass
/// of the 1 M-triangle medical body (572 k vertices) takes about 100 s on a
/// 2-core CPU, and pass 1 alone is within the method's error against ray
/// tracing (see the README's vertex AO section).
pub const ONE_PASS_ABOVE_VERTICES: usize = 100_000;

/// How many scenes' vertex AO are kept.
const CACHED_SCENES: usize = 4;

/// Which ambient occlusion the view multiplies into the ambient term.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, clap::ValueEnum)]
pub enum AoMethod {
    /// Screen-space SAO (the node), every frame.
    #[default]
    Sao,
    /// Per-vertex disk AO, computed once per scene, interpolated per pixel.
    Vertex,
    /// The product of both visibilities.
    Both,
}

impl AoMethod {
    /// Every method, in menu order.
    pub const ALL: [AoMethod; 3] = [Self::Sao, Self::Vertex, Self::Both];

    /// Menu label.
    pub fn label(self) -> &'static str {
        match self {
            Self::Sao => "SAO",
            Self::Vertex => "Vertex AO",
            Self::Both => "Both",
        }
    }

    /// Short description (tooltips, the split view's label).
    pub fn describe(self) -> &'static str {
        match self {
            Self::Sao => "SAO",
            Self::Vertex => "vertex AO",
            Self::Both => "SAO × vertex AO",
        }
    }

    /// Whether it needs the scene's vertex AO.
    pub fn needs_vertex_ao(self) -> bool {
        self != Self::Sao
    }

    /// The code display.wgsl reads (`Params::ao_method`).
    pub(crate) fn code(self) -> u32 {
        match self {
            Self::Sao => 0,
            Self::Vertex => 1,
            Self::Both => 2,
        }
    }
}

/// Identifies a scene's geometry cheaply (name, counts, the origin and each
/// object's first and last vertex): the cache key of its vertex AO.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub(crate) struct SceneKey(u64);

impl SceneKey {
    pub(crate) fn of(scene: &Scene) -> Self {
        let mut h = std::collections::hash_map::DefaultHasher::new();
        scene.name.hash(&mut h);
        scene.objects.len().hash(&mut h);
        scene.origin.to_array().map(f64::to_bits).hash(&mut h);
        for o in &scene.objects {
            (o.positions.len(), o.normals.len(), o.indices.len()).hash(&mut h);
            for p in o.positions.first().into_iter().chain(o.positions.last()) {
                p.to_array().map(f32::to_bits).hash(&mut h);
            }
        }
        Self(h.finish())
    }
}

/// A scene's vertex AO, ready to attach to the GPU scene.
#[derive(Debug)]
pub struct ComputedVertexAo {
    /// Per object, per vertex: bent normal xyz, accessibility.
    pub per_object: Vec<Vec<[f32; 4]>>,
    /// Vertices (elements) it was computed for.
    pub vertices: usize,
    /// Passes run.
    pub passes: u32,
    /// Wall time of the computation.
    pub elapsed: Duration,
}

/// Where the current scene's vertex AO stands.
#[derive(Clone, Debug)]
pub enum VertexAoStatus {
    /// Not asked for yet.
    NotComputed,
    /// Running on a background thread since `started`.
    Computing {
        /// When it started.
        started: Instant,
        /// Vertices being computed.
        vertices: usize,
        /// Passes being run.
        passes: u32,
    },
    /// Done.
    Ready(Arc<ComputedVertexAo>),
    /// The computation failed (bad mesh, invalid settings); the message says why.
    Failed(String),
}

struct Job {
    key: SceneKey,
    started: Instant,
    vertices: usize,
    passes: u32,
    rx: Receiver<Result<ComputedVertexAo, String>>,
}

/// Background computations and the cache of finished ones.
#[derive(Default)]
pub(crate) struct VertexAoJobs {
    job: Option<Job>,
    done: Vec<(SceneKey, Result<Arc<ComputedVertexAo>, String>)>,
}

/// The settings used for a scene of `vertices` vertices: the crate's
/// defaults (hierarchical, descend 4, mean of 2 passes), one pass above
/// [`ONE_PASS_ABOVE_VERTICES`].
pub fn settings_for(vertices: usize) -> sao_vertex_ao::Settings {
    let mut s = sao_vertex_ao::Settings::default();
    if vertices > ONE_PASS_ABOVE_VERTICES {
        s.passes = 1;
    }
    s
}

fn vertex_count(scene: &Scene) -> usize {
    scene.objects.iter().map(|o| o.positions.len()).sum()
}

impl VertexAoJobs {
    /// The status for `key`.
    pub(crate) fn status(&self, key: SceneKey) -> VertexAoStatus {
        if let Some((_, r)) = self.done.iter().find(|(k, _)| *k == key) {
            return match r {
                Ok(v) => VertexAoStatus::Ready(v.clone()),
                Err(e) => VertexAoStatus::Failed(e.clone()),
            };
        }
        match &self.job {
            Some(j) if j.key == key => VertexAoStatus::Computing {
                started: j.started,
                vertices: j.vertices,
                passes: j.passes,
            },
            _ => VertexAoStatus::NotComputed,
        }
    }

    /// Starts computing `scene`'s vertex AO unless it is cached or running.
    /// A job for another scene still running is left to finish (it cannot be
    /// interrupted) and its result is cached; this one starts after it.
    pub(crate) fn request(&mut self, scene: &Scene) {
        let key = SceneKey::of(scene);
        if self.done.iter().any(|(k, _)| *k == key) || self.job.is_some() {
            return;
        }
        let vertices = vertex_count(scene);
        let settings = settings_for(vertices);
        let (tx, rx) = std::sync::mpsc::channel();
        let scene = scene.clone();
        let spawned = std::thread::Builder::new()
            .name("vertex AO".into())
            .spawn(move || {
                let started = Instant::now();
                let result = std::panic::catch_unwind(std::panic::AssertUnwindSafe(|| {
                    sao_vertex_ao::scene_ao_cpu(&scene, &settings)
                }));
                let result = match result {
                    Ok(Ok(per_object)) => Ok(ComputedVertexAo {
                        per_object: per_object.iter().map(|v| v.interleaved()).collect(),
                        vertices,
                        passes: settings.passes,
                        elapsed: started.elapsed(),
                    }),
                    Ok(Err(e)) => Err(e.to_string()),
                    Err(panic) => Err(format!(
                        "the computation stopped: {}",
                        panic_message(panic.as_ref())
                    )),
                };
                let _ = tx.send(result);
            });
        match spawned {
            Ok(_) => {
                self.job = Some(Job {
                    key,
                    started: Instant::now(),
                    vertices,
                    passes: settings.passes,
                    rx,
                })
            }
            Err(e) => self.finish(key, Err(format!("cannot start a thread: {e}"))),
        }
    }

    /// Takes a finished job's result into the cache. Returns true when one came in.
    pub(crate) fn poll(&mut self) -> bool {
        let Some(job) = &self.job else {
            return false;
        };
        let result = match job.rx.try_recv() {
            Ok(r) => r.map(Arc::new),
            Err(TryRecvError::Empty) => return false,
            Err(TryRecvError::Disconnected) => Err("the vertex AO thread stopped".into()),
        };
        let key = job.key;
        self.job = None;
        self.finish(key, result);
        true
    }

    /// Whether a computation is running.
    pub(crate) fn busy(&self) -> bool {
        self.job.is_some()
    }

    /// Marks `key`'s result as unusable (e.g. the GPU scene refused it).
    pub(crate) fn fail(&mut self, key: SceneKey, message: String) {
        self.done.retain(|(k, _)| *k != key);
        self.finish(key, Err(message));
    }

    fn finish(&mut self, key: SceneKey, result: Result<Arc<ComputedVertexAo>, String>) {
        self.done.retain(|(k, _)| *k != key);
        self.done.push((key, result));
        if self.done.len() > CACHED_SCENES {
            drop(self.done.remove(0));
        }
    }
}

fn panic_message(panic: &(dyn std::any::Any + Send)) -> String {
    panic
        .downcast_ref::<&str>()
        .map(|s| s.to_string())
        .or_else(|| panic.downcast_ref::<String>().cloned())
        .unwrap_or_else(|| "panic".into())
}
