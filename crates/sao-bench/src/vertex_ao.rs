//! The sweep's vertex AO group: what the classical per-vertex disk method
//! (`sao-vertex-ao`) costs to compute, beside SAO's per-frame cost.
//!
//! Per scene: the element and tree builds (time, bytes), the hierarchy's
//! pass-1 error against the exact sum on a few evenly spaced receivers, and
//! four measurements, {exact, hierarchical} x {CPU (rayon), GPU (wgpu)}:
//! median wall time of whole computations (`passes` passes each) and the
//! memory each holds.
//!
//! A measurement whose estimated time exceeds the limit is **extrapolated, not
//! run**; every measurement records its estimate and how it was obtained:
//! - CPU: `cpu::gather` (pass 1) on the check's receivers, timed, times
//!   `n / K` receivers times the passes.
//! - GPU: the CPU time of the same sum on the same scene (measured, else its
//!   estimate) times a GPU/CPU ratio: of the same sum on an earlier scene
//!   where both were measured, else of the exact sum on [`PROBE`] of this
//!   scene's elements (1 pass, fastest of 2 runs each; computed once per group).
//!
//! Estimates are guides, not bounds: on lavapipe the GPU/CPU ratio of the
//! exact sum grows with the mesh (first measured here on a quiet machine: 8.1
//! on the probe's 1,024 elements, 10.2 on the courtyard's 9,681; 16 with
//! other work running), so a probe-based GPU estimate can be low. Once a
//! measurement runs, the limit holds from its first run on: no further run
//! starts that would take it past the limit.

use crate::config::{Device, Sum, VertexAoConfig};
use crate::results::{Build, HierarchyCheck, Measurement, VertexAoResult, WallTime, short};
use crate::scenes::load;
use crate::stats::Stats;
use sao_testkit::Gpu;
use sao_vertex_ao::gpu::GpuVertexAo;
use sao_vertex_ao::{Elements, Method, Settings, Tree, cpu};
use std::time::Instant;

/// Elements of the GPU/CPU ratio probe (an evenly spaced subset of a scene).
pub const PROBE: usize = 1024;

impl VertexAoConfig {
    /// The settings of one computation with `method`.
    fn settings(&self, method: Method) -> Settings {
        Settings {
            passes: self.passes,
            method,
            ..Default::default()
        }
    }

    fn validate(&self) -> Result<(), String> {
        self.settings(self.method(Sum::Hierarchical))
            .validate()
            .map_err(|e| e.to_string())?;
        if !(self.limit_s.is_finite() && self.limit_s >= 0.0) {
            return Err(format!("limit_s = {} (valid: finite, >= 0)", self.limit_s));
        }
        if self.runs == 0 || self.check_receivers == 0 {
            return Err("runs and check_receivers must be at least 1".into());
        }
        Ok(())
    }

    fn method(&self, sum: Sum) -> Method {
        match sum {
            Sum::Exact => Method::Exact,
            Sum::Hierarchical => Method::Hierarchical {
                descend: self.descend,
            },
        }
    }
}

/// Bytes of the buffers `GpuVertexAo::compute_with` creates, from the sizes
/// it uses: nodes 48 B each (at least one), receivers 32 B each, weights 4 B
/// per node, the gathered output and its readback copy 16 B per receiver
/// each, and one 32 B uniform.
pub fn gpu_buffer_bytes(receivers: usize, nodes: usize) -> usize {
    let nodes = nodes.max(1);
    nodes * (size_of::<sao_vertex_ao::Node>() + 4) + receivers * (32 + 16 + 16) + 32
}

/// Runs the group on `gpu`; `log` gets a line before and after each
/// measurement and one for each failed scene. Never stops on a bad scene or a
/// failed measurement.
pub fn run(gpu: &Gpu, config: &VertexAoConfig, mut log: impl FnMut(String)) -> Vec<VertexAoResult> {
    let mut group = Group {
        gpu,
        config,
        kernel: None,
        probe: None,
        ratios: Vec::new(),
    };
    config
        .scenes
        .iter()
        .map(|name| {
            let mut out = VertexAoResult {
                scene: name.clone(),
                triangles: 0,
                elements: None,
                tree: None,
                flat: None,
                check: None,
                measurements: Vec::new(),
                error: None,
            };
            if let Err(e) = group.scene(&mut out, &mut log) {
                log(format!("vertex ao {name}: failed: {e}"));
                out.error = Some(e);
            }
            out
        })
        .collect()
}

/// The group's state across scenes.
struct Group<'a> {
    gpu: &'a Gpu,
    config: &'a VertexAoConfig,
    kernel: Option<GpuVertexAo>,
    /// GPU/CPU ratio of the exact sum on a subset, and its description.
    probe: Option<Result<(f64, String), String>>,
    /// GPU/CPU ratios measured on earlier scenes: (sum, ratio, scene).
    ratios: Vec<(Sum, f64, String)>,
}

/// What a measurement needs to know about its scene.
struct Here<'s> {
    /// The scene's short name.
    name: &'s str,
    elements: &'s Elements,
    check: &'s HierarchyCheck,
    /// The scene's measurements so far.
    earlier: &'s [Measurement],
}

/// Wall ms of `f`.
fn timed<T>(f: impl FnOnce() -> T) -> (T, f64) {
    let t = Instant::now();
    let v = f();
    (v, t.elapsed().as_secs_f64() * 1e3)
}

/// Seconds as "12.3 ms" below one second, "4.56 s" above.
fn secs(s: f64) -> String {
    if s < 1.0 {
        format!("{:.3} ms", s * 1e3)
    } else {
        format!("{s:.2} s")
    }
}

/// The fastest of 2 runs of `f`, wall ms.
fn fastest(mut f: impl FnMut() -> Result<(), sao_vertex_ao::Error>) -> Result<f64, String> {
    let mut best = f64::INFINITY;
    for _ in 0..2 {
        let (r, ms) = timed(&mut f);
        r.map_err(|e| e.to_string())?;
        best = best.min(ms);
    }
    Ok(best)
}

/// `k` evenly spaced element indices out of `n` (all of them when `k >= n`).
fn spaced(n: usize, k: usize) -> Vec<u32> {
    let step = (n / k.max(1)).max(1);
    (0..n).step_by(step).take(k).map(|i| i as u32).collect()
}

impl Group<'_> {
    fn scene(
        &mut self,
        out: &mut VertexAoResult,
        log: &mut impl FnMut(String),
    ) -> Result<(), String> {
        self.config.validate()?;
        let scene = load(&out.scene)?;
        out.triangles = scene.triangle_count();
        let (elements, ms) = timed(|| Elements::from_scene(&scene));
        let elements = elements.map_err(|e| format!("{}: {e}", out.scene))?;
        if elements.is_empty() {
            return Err(format!("{}: no vertices", out.scene));
        }
        let n = elements.len();
        out.elements = Some(Build {
            ms,
            bytes: elements.bytes(),
            count: n,
        });
        let (tree, ms) = timed(|| Tree::build(&elements));
        out.tree = Some(Build {
            ms,
            bytes: tree.bytes(),
            count: tree.nodes().len(),
        });
        let (flat, ms) = timed(|| Tree::flat(&elements));
        out.flat = Some(Build {
            ms,
            bytes: flat.bytes(),
            count: flat.nodes().len(),
        });
        let check = self.check(&elements, &tree, &flat);
        let short = short(&out.scene).to_string();
        for (device, sum) in [
            (Device::Cpu, Sum::Hierarchical),
            (Device::Cpu, Sum::Exact),
            (Device::Gpu, Sum::Hierarchical),
            (Device::Gpu, Sum::Exact),
        ] {
            let walked = if sum == Sum::Exact { &flat } else { &tree };
            let mut m = Measurement {
                sum,
                device,
                estimate_s: None,
                estimate_how: None,
                extrapolated: false,
                time: None,
                host_bytes: elements.bytes() + walked.bytes(),
                device_bytes: match device {
                    Device::Cpu => 0,
                    Device::Gpu => gpu_buffer_bytes(n, walked.nodes().len()),
                },
                mean_accessibility: None,
                error: None,
            };
            let here = Here {
                name: &short,
                elements: &elements,
                check: &check,
                earlier: &out.measurements,
            };
            if let Err(e) = self.measure(&mut m, &here, walked, log) {
                m.error = Some(e);
            }
            out.measurements.push(m);
        }
        for sum in [Sum::Hierarchical, Sum::Exact] {
            let ms = |d| {
                out.measurements
                    .iter()
                    .find(|m| m.sum == sum && m.device == d)
                    .and_then(|m| m.time.as_ref())
                    .map(|t| t.median_ms)
            };
            if let (Some(c), Some(g)) = (ms(Device::Cpu), ms(Device::Gpu)) {
                self.ratios.push((sum, g / c, short.clone()));
            }
        }
        out.check = Some(check);
        Ok(())
    }

    /// The hierarchy against the exact sum on the configured receivers, pass 1.
    fn check(&self, elements: &Elements, tree: &Tree, flat: &Tree) -> HierarchyCheck {
        let receivers = spaced(elements.len(), self.config.check_receivers);
        let one = |sum| Settings {
            passes: 1,
            ..self.config.settings(self.config.method(sum))
        };
        let (exact, exact_ms) =
            timed(|| cpu::gather(elements, flat, &one(Sum::Exact), None, &receivers));
        let (hier, hierarchical_ms) =
            timed(|| cpu::gather(elements, tree, &one(Sum::Hierarchical), None, &receivers));
        let visits = cpu::visits(elements, tree, &one(Sum::Hierarchical), &receivers);
        let acc = |s: f32| f64::from((1.0 - s).clamp(0.0, 1.0));
        let d: Vec<f64> = hier
            .iter()
            .zip(&exact)
            .map(|(h, x)| acc(h.shadow) - acc(x.shadow))
            .collect();
        let k = d.len().max(1) as f64;
        HierarchyCheck {
            receivers: receivers.len(),
            rmse: (d.iter().map(|x| x * x).sum::<f64>() / k).sqrt(),
            max: d.iter().map(|x| x.abs()).fold(0.0, f64::max),
            bias: d.iter().sum::<f64>() / k,
            mean_visits: visits.iter().map(|&v| f64::from(v)).sum::<f64>() / k,
            exact_ms,
            hierarchical_ms,
        }
    }

    /// Estimates `m`, then runs it on `tree` unless the estimate exceeds the limit.
    fn measure(
        &mut self,
        m: &mut Measurement,
        here: &Here<'_>,
        tree: &Tree,
        log: &mut impl FnMut(String),
    ) -> Result<(), String> {
        let (elements, scene) = (here.elements, here.name);
        let name = format!("vertex ao {scene}: {} {}", m.sum, m.device);
        let (estimate, how) = match m.device {
            Device::Cpu => self.cpu_estimate(m.sum, elements.len(), here.check),
            Device::Gpu => {
                self.fits(elements.len(), tree)?;
                self.gpu_estimate(m.sum, here)?
            }
        };
        m.estimate_s = Some(estimate);
        m.estimate_how = Some(how);
        let limit = self.config.limit_s;
        if estimate > limit {
            m.extrapolated = true;
            log(format!(
                "{name}: ~{} estimated > {limit} s limit: extrapolated, not run",
                secs(estimate)
            ));
            return Ok(());
        }
        log(format!("{name}: ~{} estimated, running", secs(estimate)));
        let settings = self.config.settings(self.config.method(m.sum));
        let mut times: Vec<f64> = Vec::with_capacity(self.config.runs);
        let started = Instant::now();
        while times.len() < self.config.runs {
            // Stop where one more run like the last would pass the limit.
            let last = times.last().map_or(0.0, |ms| ms / 1e3);
            if !times.is_empty() && started.elapsed().as_secs_f64() + last > limit {
                break;
            }
            let (ao, ms) = match m.device {
                Device::Cpu => timed(|| cpu::compute_with(elements, tree, &settings)),
                Device::Gpu => {
                    let (gpu, kernel) = (self.gpu, self.kernel());
                    timed(|| {
                        kernel.compute_with(&gpu.device, &gpu.queue, elements, tree, &settings)
                    })
                }
            };
            let ao = ao.map_err(|e| e.to_string())?;
            times.push(ms);
            let mean = ao.accessibility.iter().map(|&a| f64::from(a)).sum::<f64>()
                / ao.len().max(1) as f64;
            m.mean_accessibility = Some(mean).filter(|v| v.is_finite());
        }
        let runs = times.len();
        let s = Stats::of(&times);
        m.time = Some(WallTime {
            median_ms: s.median,
            min_ms: s.min,
            max_ms: s.max,
            runs,
        });
        log(format!("{name}: median {} of {runs}", secs(s.median / 1e3)));
        Ok(())
    }

    fn cpu_estimate(&self, sum: Sum, n: usize, check: &HierarchyCheck) -> (f64, String) {
        let ms = match sum {
            Sum::Exact => check.exact_ms,
            Sum::Hierarchical => check.hierarchical_ms,
        };
        let (k, passes) = (check.receivers, self.config.passes);
        let estimate = ms / 1e3 * n as f64 / k as f64 * f64::from(passes);
        let how = format!(
            "cpu::gather (pass 1) on {k} evenly spaced receivers took {}; x {n}/{k} receivers x {passes} passes",
            secs(ms / 1e3)
        );
        (estimate, how)
    }

    /// The same sum's CPU time here times a GPU/CPU ratio.
    fn gpu_estimate(&mut self, sum: Sum, here: &Here<'_>) -> Result<(f64, String), String> {
        let cpu = here
            .earlier
            .iter()
            .find(|m| m.sum == sum && m.device == Device::Cpu)
            .ok_or("no CPU figure to scale")?;
        let (base, base_how) = match (&cpu.time, cpu.estimate_s) {
            (Some(t), _) => (t.median_ms / 1e3, "measured"),
            (None, Some(e)) => (e, "estimated"),
            (None, None) => return Err("not estimated: the CPU figure failed".into()),
        };
        let (ratio, ratio_how) = match self.ratios.iter().rev().find(|r| r.0 == sum) {
            Some((_, r, on)) => (*r, format!("{sum} on {on}, both measured")),
            None => self.probe(here.elements, here.name)?,
        };
        let how = format!(
            "CPU {sum} here ({base_how} {}) x GPU/CPU ratio {ratio:.2} ({ratio_how})",
            secs(base)
        );
        Ok((base * ratio, how))
    }

    /// The largest buffer against the device's binding limit, as `compute_with` checks it.
    fn fits(&self, n: usize, tree: &Tree) -> Result<(), String> {
        let limits = self.gpu.device.limits();
        let limit = limits
            .max_storage_buffer_binding_size
            .min(limits.max_buffer_size);
        let largest = tree
            .bytes()
            .max(size_of::<sao_vertex_ao::Node>())
            .max(32 * n) as u64;
        if largest > limit {
            return Err(format!(
                "too large for this device: {largest} bytes in one storage buffer, the device allows {limit}"
            ));
        }
        Ok(())
    }

    fn kernel(&mut self) -> &GpuVertexAo {
        let device = &self.gpu.device;
        self.kernel.get_or_insert_with(|| GpuVertexAo::new(device))
    }

    /// The GPU/CPU ratio of the exact sum on [`PROBE`] evenly spaced elements
    /// of this scene, and how it was measured (computed once per group).
    fn probe(&mut self, elements: &Elements, scene: &str) -> Result<(f64, String), String> {
        if self.probe.is_none() {
            self.probe = Some(self.measure_probe(elements, scene));
        }
        self.probe.clone().expect("just set")
    }

    fn measure_probe(&mut self, elements: &Elements, scene: &str) -> Result<(f64, String), String> {
        let picked = spaced(elements.len(), PROBE);
        let pick = |v: &[glam::Vec3]| picked.iter().map(|&i| v[i as usize]).collect();
        let areas = picked
            .iter()
            .map(|&i| elements.areas()[i as usize])
            .collect();
        let sub = Elements::from_parts(pick(elements.positions()), pick(elements.normals()), areas)
            .map_err(|e| e.to_string())?;
        let flat = Tree::flat(&sub);
        let one = Settings {
            passes: 1,
            ..self.config.settings(Method::Exact)
        };
        let cpu_ms = fastest(|| cpu::compute_with(&sub, &flat, &one).map(drop))?;
        let (gpu, kernel) = (self.gpu, self.kernel());
        let gpu_ms = fastest(|| {
            kernel
                .compute_with(&gpu.device, &gpu.queue, &sub, &flat, &one)
                .map(drop)
        })?;
        let how = format!(
            "exact sum on {} of {scene}'s elements, 1 pass, fastest of 2 runs: GPU {}, CPU {}",
            sub.len(),
            secs(gpu_ms / 1e3),
            secs(cpu_ms / 1e3)
        );
        Ok((gpu_ms / cpu_ms, how))
    }
}
