//! Debug views: read `ao`, `bent_normals` (+ `normals`) or `normals` and
//! write `debug_view` (Rgba8Unorm), so one can see what a pass produced.

use super::{COLOR_FORMAT, COLOR_USAGE};
use crate::kernel::{Kernel, placeholder, uniform};
use crate::names::{AO, BENT_NORMALS, DEBUG_VIEW, NORMALS};
use crate::{EncodeContext, GraphError, Node, NodeIo, PrepareContext, TextureDesc};

/// What a [`DebugView`] shows.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum DebugMode {
    /// SAO visibility as grey.
    Ao = 0,
    /// Bent normals as `xyz * 0.5 + 0.5` (the prepass normals if the SAO node gave none).
    BentNormals = 1,
    /// Prepass normals as `xyz * 0.5 + 0.5`.
    Normals = 2,
}

/// A debug view node.
pub struct DebugView {
    kernel: Kernel,
    uniform: wgpu::Buffer,
    mode: DebugMode,
    no_ao: wgpu::TextureView,
    no_bent: wgpu::TextureView,
    bound: Option<(wgpu::BindGroup, (u32, u32))>,
}

impl DebugView {
    /// Compiles the view.
    pub fn new(device: &wgpu::Device, mode: DebugMode) -> Self {
        let source = concat!(
            include_str!("../shaders/common.wgsl"),
            include_str!("../shaders/debug_view.wgsl")
        );
        Self {
            kernel: Kernel::new(device, "debug view", source, "main"),
            uniform: uniform(device, "debug view", 16),
            mode,
            no_ao: placeholder(device, wgpu::TextureFormat::R32Float),
            no_bent: placeholder(device, wgpu::TextureFormat::Rgba16Float),
            bound: None,
        }
    }
}

impl Node for DebugView {
    fn name(&self) -> &'static str {
        "debug view"
    }

    fn io(&self) -> NodeIo {
        NodeIo::default()
            .read(NORMALS)
            .read_if(self.mode == DebugMode::Ao, AO)
            .read_if(self.mode == DebugMode::BentNormals, BENT_NORMALS)
            .write(DEBUG_VIEW, TextureDesc::full(COLOR_FORMAT, COLOR_USAGE))
    }

    fn prepare(&mut self, cx: &PrepareContext<'_>) -> Result<(), GraphError> {
        let res = cx.resources;
        let need = |name| {
            res.get(name).ok_or(GraphError::NotProvided {
                node: "debug view",
                resource: name,
            })
        };
        let normals = need(NORMALS)?;
        let out = need(DEBUG_VIEW)?;
        let ao = if self.mode == DebugMode::Ao {
            &need(AO)?.view
        } else {
            &self.no_ao
        };
        let bent = res.view(BENT_NORMALS);
        let mode = [self.mode as u32, u32::from(bent.is_some()), 0, 0];
        cx.queue
            .write_buffer(&self.uniform, 0, bytemuck::cast_slice(&mode));
        use wgpu::BindingResource as R;
        let bind_group = self.kernel.bind(
            cx.device,
            &[
                self.uniform.as_entire_binding(),
                R::TextureView(&normals.view),
                R::TextureView(ao),
                R::TextureView(bent.unwrap_or(&self.no_bent)),
                R::TextureView(&out.view),
            ],
        );
        let size = out
            .texture
            .as_ref()
            .map_or((1, 1), |t| (t.width(), t.height()));
        self.bound = Some((bind_group, size));
        Ok(())
    }

    fn encode(&self, encoder: &mut wgpu::CommandEncoder, cx: &mut EncodeContext<'_>) {
        self.kernel.encode(encoder, cx, self.bound.as_ref());
    }
}
