//! The one piece of pass boilerplate every SAO pass shares: a compute pipeline
//! with an explicit bind-group layout built from a list of slots, plus the
//! shader source assembly (`common.wgsl` prepended to the pass's file), and
//! the error scopes `prepare` creates resources in.

use crate::SaoError;

/// What a binding slot holds. Binding indices follow the slice order.
#[derive(Clone, Copy)]
pub(crate) enum Slot {
    /// The shared `Params` uniform block.
    Uniform,
    /// A depth texture read with `textureLoad` (`texture_depth_2d`).
    Depth,
    /// A multisampled depth texture (`texture_depth_multisampled_2d`).
    DepthMultisampled,
    /// A float texture read with `textureLoad` only (not filterable).
    Texture,
    /// A multisampled float texture (`texture_multisampled_2d<f32>`).
    TextureMultisampled,
    /// An unsigned-integer texture read with `textureLoad` (`texture_2d<u32>`).
    TextureUint,
    /// A write-only storage texture of this format.
    Storage(wgpu::TextureFormat),
}

/// `common.wgsl` (sao-core's) followed by a pass's own source.
pub(crate) fn shader_source(pass: &str) -> String {
    sao_core::shaders::with_common(pass)
}

pub(crate) struct Kernel {
    pub pipeline: wgpu::ComputePipeline,
    layout: wgpu::BindGroupLayout,
    label: &'static str,
}

impl Kernel {
    /// Compiles `source` (a pass file; `common.wgsl` is prepended) with entry
    /// point `main` and the given override constants.
    pub fn new(
        device: &wgpu::Device,
        label: &'static str,
        source: &str,
        slots: &[Slot],
        constants: &[(&str, f64)],
    ) -> Self {
        let entries: Vec<_> = slots
            .iter()
            .enumerate()
            .map(|(i, slot)| wgpu::BindGroupLayoutEntry {
                binding: i as u32,
                visibility: wgpu::ShaderStages::COMPUTE,
                ty: match *slot {
                    Slot::Uniform => wgpu::BindingType::Buffer {
                        ty: wgpu::BufferBindingType::Uniform,
                        has_dynamic_offset: false,
                        min_binding_size: None,
                    },
                    Slot::Depth => wgpu::BindingType::Texture {
                        sample_type: wgpu::TextureSampleType::Depth,
                        view_dimension: wgpu::TextureViewDimension::D2,
                        multisampled: false,
                    },
                    Slot::DepthMultisampled => wgpu::BindingType::Texture {
                        sample_type: wgpu::TextureSampleType::Depth,
                        view_dimension: wgpu::TextureViewDimension::D2,
                        multisampled: true,
                    },
                    Slot::Texture => wgpu::BindingType::Texture {
                        sample_type: wgpu::TextureSampleType::Float { filterable: false },
                        view_dimension: wgpu::TextureViewDimension::D2,
                        multisampled: false,
                    },
                    Slot::TextureUint => wgpu::BindingType::Texture {
                        sample_type: wgpu::TextureSampleType::Uint,
                        view_dimension: wgpu::TextureViewDimension::D2,
                        multisampled: false,
                    },
                    Slot::TextureMultisampled => wgpu::BindingType::Texture {
                        sample_type: wgpu::TextureSampleType::Float { filterable: false },
                        view_dimension: wgpu::TextureViewDimension::D2,
                        multisampled: true,
                    },
                    Slot::Storage(format) => wgpu::BindingType::StorageTexture {
                        access: wgpu::StorageTextureAccess::WriteOnly,
                        format,
                        view_dimension: wgpu::TextureViewDimension::D2,
                    },
                },
                count: None,
            })
            .collect();
        let layout = device.create_bind_group_layout(&wgpu::BindGroupLayoutDescriptor {
            label: Some(label),
            entries: &entries,
        });
        let pipeline = Self::pipeline(device, label, &layout, source, constants);
        Self {
            pipeline,
            layout,
            label,
        }
    }

    /// The same kernel compiled with other override constants; it shares this
    /// kernel's bind-group layout, so bind groups work with either.
    pub fn variant(
        &self,
        device: &wgpu::Device,
        label: &'static str,
        source: &str,
        constants: &[(&str, f64)],
    ) -> Self {
        let pipeline = Self::pipeline(device, label, &self.layout, source, constants);
        Self {
            pipeline,
            layout: self.layout.clone(),
            label,
        }
    }

    fn pipeline(
        device: &wgpu::Device,
        label: &'static str,
        layout: &wgpu::BindGroupLayout,
        source: &str,
        constants: &[(&str, f64)],
    ) -> wgpu::ComputePipeline {
        let module = device.create_shader_module(wgpu::ShaderModuleDescriptor {
            label: Some(label),
            source: wgpu::ShaderSource::Wgsl(shader_source(source).into()),
        });
        let pipeline_layout = device.create_pipeline_layout(&wgpu::PipelineLayoutDescriptor {
            label: Some(label),
            bind_group_layouts: &[Some(layout)],
            immediate_size: 0,
        });
        device.create_compute_pipeline(&wgpu::ComputePipelineDescriptor {
            label: Some(label),
            layout: Some(&pipeline_layout),
            module: &module,
            entry_point: Some("main"),
            compilation_options: wgpu::PipelineCompilationOptions {
                constants,
                zero_initialize_workgroup_memory: false,
            },
            cache: None,
        })
    }

    /// A bind group whose binding i is `resources[i]`.
    pub fn bind(
        &self,
        device: &wgpu::Device,
        resources: &[wgpu::BindingResource<'_>],
    ) -> wgpu::BindGroup {
        let entries: Vec<_> = resources
            .iter()
            .enumerate()
            .map(|(i, r)| wgpu::BindGroupEntry {
                binding: i as u32,
                resource: r.clone(),
            })
            .collect();
        device.create_bind_group(&wgpu::BindGroupDescriptor {
            label: Some(self.label),
            layout: &self.layout,
            entries: &entries,
        })
    }

    /// Records one dispatch of `width` x `height` invocations in 8x8 groups
    /// (one per pixel, or per 2x2 quad for the sampling pass).
    pub fn dispatch(
        &self,
        pass: &mut wgpu::ComputePass<'_>,
        bind_group: &wgpu::BindGroup,
        width: u32,
        height: u32,
    ) {
        pass.set_pipeline(&self.pipeline);
        pass.set_bind_group(0, bind_group, &[]);
        pass.dispatch_workgroups(width.div_ceil(8), height.div_ceil(8), 1);
    }
}

/// Variant index of the flags `on` (bit i is flag i).
fn flag_index(on: &[bool]) -> usize {
    on.iter()
        .enumerate()
        .fold(0, |acc, (bit, &set)| acc | usize::from(set) << bit)
}

/// `base` plus each flag set to bit i of `index` (0 or 1).
fn flag_constants(
    base: &[(&'static str, f64)],
    flags: &[&'static str],
    index: usize,
) -> Vec<(&'static str, f64)> {
    let mut c = base.to_vec();
    for (bit, flag) in flags.iter().enumerate() {
        c.push((*flag, f64::from(u8::from(index >> bit & 1 == 1))));
    }
    c
}

/// One pass with on/off override constants (`flags`, each 0 or 1), every
/// combination sharing one bind-group layout, so one bind group works with
/// any of them. Only the all-off combination is compiled up front (it holds
/// the layout); the others are compiled by [`Self::ensure`] when `prepare`
/// first needs them, so a node never pays for combinations it does not run.
pub(crate) struct Variants {
    label: &'static str,
    source: String,
    base: Vec<(&'static str, f64)>,
    flags: &'static [&'static str],
    /// Every flag off: always compiled, it holds the layout.
    first: Kernel,
    /// Combination [`flag_index`] i at `rest[i - 1]`, once compiled.
    rest: Vec<Option<Kernel>>,
}

impl Variants {
    /// Compiles the combination with every flag off, with `base` constants.
    pub fn new(
        device: &wgpu::Device,
        label: &'static str,
        source: &str,
        slots: &[Slot],
        base: &[(&'static str, f64)],
        flags: &'static [&'static str],
    ) -> Self {
        let first = Kernel::new(
            device,
            label,
            source,
            slots,
            &flag_constants(base, flags, 0),
        );
        Self {
            label,
            source: source.to_owned(),
            base: base.to_vec(),
            flags,
            first,
            rest: (1..1usize << flags.len()).map(|_| None).collect(),
        }
    }

    /// The combination `index` compiled with `base` constants, sharing the layout.
    fn compile(&self, device: &wgpu::Device, base: &[(&'static str, f64)], index: usize) -> Kernel {
        self.first.variant(
            device,
            self.label,
            &self.source,
            &flag_constants(base, self.flags, index),
        )
    }

    /// Compiles the variant with flag i set to `on[i]` (inside error scopes)
    /// unless it is built; a failed compile leaves nothing behind.
    pub fn ensure(&mut self, device: &wgpu::Device, on: &[bool]) -> Result<(), SaoError> {
        let index = flag_index(on);
        if index > 0 && self.rest[index - 1].is_none() {
            let kernel = captured(device, || self.compile(device, &self.base, index))?;
            self.rest[index - 1] = Some(kernel);
        }
        Ok(())
    }

    /// The same pass compiled again with other `base` constants (same
    /// flags): the combinations built here are built there too. It shares
    /// this one's bind-group layout, so bind groups made for either work
    /// with both.
    pub fn with_base(&self, device: &wgpu::Device, base: &[(&'static str, f64)]) -> Self {
        let rest = self
            .rest
            .iter()
            .enumerate()
            .map(|(i, k)| k.as_ref().map(|_| self.compile(device, base, i + 1)))
            .collect();
        Self {
            label: self.label,
            source: self.source.clone(),
            base: base.to_vec(),
            flags: self.flags,
            first: self.compile(device, base, 0),
            rest,
        }
    }

    /// The variant with flag i set to `on[i]`, if [`Self::ensure`] built it.
    pub fn get(&self, on: &[bool]) -> Option<&Kernel> {
        match flag_index(on) {
            0 => Some(&self.first),
            i => self.rest[i - 1].as_ref(),
        }
    }

    /// The variant with flag i set to `on[i]` compiled once more with
    /// `extra` constants beside the base ones (for example a count fixed per
    /// pipeline); it shares the layout, so this set's bind groups work with it.
    pub fn specialise(
        &self,
        device: &wgpu::Device,
        extra: &[(&'static str, f64)],
        on: &[bool],
    ) -> Kernel {
        let mut base = self.base.clone();
        base.extend_from_slice(extra);
        self.compile(device, &base, flag_index(on))
    }

    /// A bind group for every variant (they share the layout).
    pub fn bind(
        &self,
        device: &wgpu::Device,
        resources: &[wgpu::BindingResource<'_>],
    ) -> wgpu::BindGroup {
        self.first.bind(device, resources)
    }
}

/// A 2D texture with the usages every SAO target needs.
pub(crate) fn target(
    device: &wgpu::Device,
    label: &str,
    format: wgpu::TextureFormat,
    width: u32,
    height: u32,
    mips: u32,
) -> wgpu::Texture {
    texture(
        device,
        label,
        format,
        (width, height),
        mips,
        wgpu::TextureUsages::STORAGE_BINDING
            | wgpu::TextureUsages::TEXTURE_BINDING
            | wgpu::TextureUsages::COPY_SRC,
    )
}

/// A 2D texture of `mips` levels with the given usages.
pub(crate) fn texture(
    device: &wgpu::Device,
    label: &str,
    format: wgpu::TextureFormat,
    (width, height): (u32, u32),
    mips: u32,
    usage: wgpu::TextureUsages,
) -> wgpu::Texture {
    device.create_texture(&wgpu::TextureDescriptor {
        label: Some(label),
        size: wgpu::Extent3d {
            width,
            height,
            depth_or_array_layers: 1,
        },
        mip_level_count: mips,
        sample_count: 1,
        dimension: wgpu::TextureDimension::D2,
        format,
        usage,
        view_formats: &[],
    })
}

/// A view of one mip level.
pub(crate) fn level_view(texture: &wgpu::Texture, level: u32) -> wgpu::TextureView {
    texture.create_view(&wgpu::TextureViewDescriptor {
        base_mip_level: level,
        mip_level_count: Some(1),
        ..Default::default()
    })
}

/// Runs `f` inside wgpu error scopes (validation, out of memory, internal)
/// and returns its value, or the first error wgpu reported while it ran as a
/// typed error. Each scope's result is awaited (on native backends it is
/// ready at once, so this never blocks there).
pub(crate) fn captured<T>(device: &wgpu::Device, f: impl FnOnce() -> T) -> Result<T, SaoError> {
    use wgpu::ErrorFilter as F;
    let scopes = [F::Internal, F::OutOfMemory, F::Validation].map(|f| device.push_error_scope(f));
    let value = f();
    let mut first = None;
    // Innermost first: scopes are a stack.
    for scope in scopes.into_iter().rev() {
        if let Some(e) = wait(scope.pop()) {
            first.get_or_insert(e);
        }
    }
    match first {
        None => Ok(value),
        Some(e @ wgpu::Error::OutOfMemory { .. }) => Err(SaoError::OutOfMemory(e.to_string())),
        Some(e) => Err(SaoError::Wgpu(e.to_string())),
    }
}

/// Drives a future to completion on this thread, parking it while the
/// future is pending (woken by its waker). For wgpu's error-scope futures,
/// which native backends resolve at once.
fn wait<F: Future>(future: F) -> F::Output {
    struct Unpark(std::thread::Thread);
    impl std::task::Wake for Unpark {
        fn wake(self: std::sync::Arc<Self>) {
            self.0.unpark();
        }
    }
    let waker = std::task::Waker::from(std::sync::Arc::new(Unpark(std::thread::current())));
    let mut cx = std::task::Context::from_waker(&waker);
    let mut future = std::pin::pin!(future);
    loop {
        match future.as_mut().poll(&mut cx) {
            std::task::Poll::Ready(v) => return v,
            std::task::Poll::Pending => std::thread::park(),
        }
    }
}
