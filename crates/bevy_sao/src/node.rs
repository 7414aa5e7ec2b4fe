//! The passes, recorded in the camera's `Core3d` schedule between the
//! prepass and the main pass. Reads the view's prepass depth (and normals)
//! and [`SaoViewResources`]; writes the z pyramid, the visibility pair and
//! the output texture, in the order of the wgpu node: linear depth, mip
//! pyramid, sampling, blur H, blur V, output. While a pipeline is still
//! compiling, the output is cleared to 1 (no occlusion) instead.

use bevy::color::LinearRgba;
use bevy::core_pipeline::prepass::ViewPrepassTextures;
use bevy::ecs::prelude::*;
use bevy::render::diagnostic::RecordDiagnostics;
use bevy::render::render_resource::*;
use bevy::render::renderer::{RenderContext, ViewQuery};

use crate::pipelines::SaoPipelines;
use crate::prepare::SaoViewResources;

/// Workgroup side of every compute pass (`@workgroup_size(8, 8)`).
const GROUP: u32 = 8;

fn level_view(texture: &Texture, level: u32) -> TextureView {
    texture.create_view(&TextureViewDescriptor {
        label: Some("sao pyramid level"),
        base_mip_level: level,
        mip_level_count: Some(1),
        ..Default::default()
    })
}

fn level_size((w, h): (u32, u32), level: u32) -> (u32, u32) {
    ((w >> level).max(1), (h >> level).max(1))
}

fn dispatch(
    pass: &mut ComputePass<'_>,
    pipeline: &ComputePipeline,
    group: &BindGroup,
    (w, h): (u32, u32),
) {
    pass.set_pipeline(pipeline);
    pass.set_bind_group(0, group, &[]);
    pass.dispatch_workgroups(w.div_ceil(GROUP), h.div_ceil(GROUP), 1);
}

pub(crate) fn sao(
    view: ViewQuery<(&SaoViewResources, &ViewPrepassTextures)>,
    pipelines: Res<SaoPipelines>,
    cache: Res<PipelineCache>,
    mut ctx: RenderContext,
) {
    let (res, prepass) = view.into_inner();
    let output_view = &res.output.default_view;
    let Some(depth) = prepass.depth.as_ref() else {
        clear_output(&mut ctx, output_view);
        return;
    };
    let depth_texture = &depth.texture.texture;
    let normal = prepass
        .normal
        .as_ref()
        .filter(|_| res.pipelines.normals)
        .map(|n| &n.texture);
    let ms_depth = depth_texture.sample_count() > 1;
    let ms_normals = normal.is_some_and(|n| n.texture.sample_count() > 1);
    let p = &res.pipelines;
    let get = |id| cache.get_compute_pipeline(id);
    let (Some(linear_depth), Some(mip), Some(sample_ao), Some(blur_h), Some(blur_v), Some(output)) = (
        get(p.linear_depth[usize::from(ms_depth)]),
        get(p.mip),
        get(p.sample_ao[usize::from(ms_normals)]),
        get(p.blur[0]),
        get(p.blur[1]),
        cache.get_render_pipeline(pipelines.output_pipeline),
    ) else {
        clear_output(&mut ctx, output_view);
        return;
    };
    // No normals when the camera lost its normal prepass: the variant was
    // compiled with the buffer, so bind the stand-in only when asked for none.
    if res.pipelines.normals && normal.is_none() {
        clear_output(&mut ctx, output_view);
        return;
    }

    let device = ctx.render_device().clone();
    let uniform = res.uniform.as_entire_binding();
    let d = &res.derived;
    let pyramid_levels: Vec<TextureView> = (0..=d.max_mip)
        .map(|m| level_view(&res.pyramid.texture, m))
        .collect();
    let layout = |desc| cache.get_bind_group_layout(desc);

    let depth_group = device.create_bind_group(
        "sao linear depth",
        &layout(&pipelines.linear_depth_layout[usize::from(ms_depth)]),
        &BindGroupEntries::sequential((
            uniform.clone(),
            &depth.texture.default_view,
            &pyramid_levels[0],
        )),
    );
    let mip_groups: Vec<BindGroup> = pyramid_levels
        .windows(2)
        .map(|pair| {
            device.create_bind_group(
                "sao mip pyramid",
                &layout(&pipelines.mip_layout),
                &BindGroupEntries::sequential((uniform.clone(), &pair[0], &pair[1])),
            )
        })
        .collect();
    let normal_view = normal.map_or(&pipelines.unused_normals, |n| &n.default_view);
    let sample_group = device.create_bind_group(
        "sao sampling",
        &layout(&pipelines.sample_ao_layout[usize::from(ms_normals)]),
        &BindGroupEntries::sequential((
            uniform.clone(),
            &res.pyramid.default_view,
            normal_view,
            &res.ao[0].default_view,
            &pipelines.unused_bent_dst,
        )),
    );
    let blur_group = |from: usize, to: usize| {
        device.create_bind_group(
            "sao bilateral blur",
            &layout(&pipelines.blur_layout),
            &BindGroupEntries::sequential((
                uniform.clone(),
                &res.ao[from].default_view,
                &res.ao[to].default_view,
                &pipelines.unused_bent_src,
                &pipelines.unused_bent_dst,
            )),
        )
    };
    let blur_groups = d.blur.then(|| [blur_group(0, 1), blur_group(1, 0)]);
    let output_group = device.create_bind_group(
        "sao output",
        &layout(&pipelines.output_layout),
        &BindGroupEntries::single(&res.ao[0].default_view),
    );

    let diagnostics = ctx.diagnostic_recorder();
    let diagnostics = diagnostics.as_deref();
    let span = diagnostics.time_span(ctx.command_encoder(), "sao");
    let encoder = ctx.command_encoder();
    encoder.push_debug_group("sao");
    {
        let mut pass = encoder.begin_compute_pass(&ComputePassDescriptor {
            label: Some("sao"),
            timestamp_writes: None,
        });
        dispatch(&mut pass, linear_depth, &depth_group, d.size);
        for (m, group) in mip_groups.iter().enumerate() {
            dispatch(&mut pass, mip, group, level_size(d.size, m as u32 + 1));
        }
        // One sampling invocation per 2x2 quad.
        let quads = (d.size.0.div_ceil(2), d.size.1.div_ceil(2));
        dispatch(&mut pass, sample_ao, &sample_group, quads);
        if let Some([h, v]) = &blur_groups {
            dispatch(&mut pass, blur_h, h, d.size);
            dispatch(&mut pass, blur_v, v, d.size);
        }
    }
    {
        let mut pass = encoder.begin_render_pass(&RenderPassDescriptor {
            label: Some("sao output"),
            color_attachments: &cleared_to_one(output_view),
            ..Default::default()
        });
        pass.set_pipeline(output);
        pass.set_bind_group(0, &output_group, &[]);
        pass.draw(0..3, 0..1);
    }
    encoder.pop_debug_group();
    span.end(ctx.command_encoder());
}

/// The output as the one colour attachment of a pass, cleared to 1 first.
fn cleared_to_one(view: &TextureView) -> [Option<RenderPassColorAttachment<'_>>; 1] {
    [Some(RenderPassColorAttachment {
        view,
        depth_slice: None,
        resolve_target: None,
        ops: Operations {
            load: LoadOp::Clear(LinearRgba::WHITE.into()),
            store: StoreOp::Store,
        },
    })]
}

/// Visibility 1 everywhere: what a frame gets before the pipelines exist.
fn clear_output(ctx: &mut RenderContext, view: &TextureView) {
    let _ = ctx
        .command_encoder()
        .begin_render_pass(&RenderPassDescriptor {
            label: Some("sao output (not ready: cleared to 1)"),
            color_attachments: &cleared_to_one(view),
            ..Default::default()
        });
}
