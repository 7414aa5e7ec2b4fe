//! The passes, recorded in the camera's `Core3d` schedule between the
//! prepass and the main pass. Reads the view's prepass depth (and normals)
//! and [`SaoViewResources`]; writes the z pyramid, the visibility pair and
//! the output texture, in the order of the wgpu node: linear depth, mip
//! pyramid, sampling (at the working level, with temporal accumulation
//! fused in when the view has a history), blur H, blur V (working level),
//! upsample (reduced levels only), output; for a viewport smaller than its
//! target, crop first and place instead of output. While a pipeline is
//! still compiling, the output is cleared to 1 (no occlusion) instead.

use bevy::color::LinearRgba;
use bevy::core_pipeline::prepass::ViewPrepassTextures;
use bevy::ecs::prelude::*;
use bevy::render::diagnostic::RecordDiagnostics;
use bevy::render::render_resource::*;
use bevy::render::renderer::{RenderContext, ViewQuery};

use std::sync::atomic::Ordering;

use crate::pipelines::SaoPipelines;
use crate::view::{ExtractedSao, SaoHistory, SaoViewResources};
use crate::viewport;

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
    view: ViewQuery<(
        &SaoViewResources,
        &ExtractedSao,
        &ViewPrepassTextures,
        Option<&SaoHistory>,
    )>,
    pipelines: Res<SaoPipelines>,
    cache: Res<PipelineCache>,
    mut ctx: RenderContext,
) {
    let (res, sao, prepass, history) = view.into_inner();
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
    let d = &res.sizes;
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
    // The optional pass: upsample (reduced level).
    let upsample = match d.level > 0 {
        true => match get(p.upsample) {
            Some(u) => Some(u),
            None => {
                clear_output(&mut ctx, output_view);
                return;
            }
        },
        false => None,
    };
    // With temporal on, the sampling variant reads and writes the history:
    // no history yet means no frame.
    let temporal = match (sao.temporal, history) {
        (None, _) => None,
        (Some((frames, parity)), history) => {
            match history.and_then(|h| Some((h, &h.textures.as_ref()?.1))) {
                Some((h, textures)) => Some((frames, parity, h, textures)),
                None => {
                    clear_output(&mut ctx, output_view);
                    return;
                }
            }
        }
    };
    // No normals when the camera lost its normal prepass: the variant was
    // compiled with the buffer, so bind the stand-in only when asked for none.
    if res.pipelines.normals && normal.is_none() {
        clear_output(&mut ctx, output_view);
        return;
    }
    // A viewport smaller than its target: crop and place, or nothing yet.
    let viewport = match &res.crop {
        None => None,
        Some(crop) => {
            let get = |id| cache.get_render_pipeline(id);
            match (get(pipelines.viewport.crop), get(pipelines.viewport.place)) {
                (Some(c), Some(p)) => Some((crop, c, p)),
                _ => {
                    clear_output(&mut ctx, output_view);
                    return;
                }
            }
        }
    };

    let device = ctx.render_device().clone();
    let uniform = res.uniform.as_entire_binding();
    let pyramid_levels: Vec<TextureView> = (0..=d.max_mip)
        .map(|m| level_view(&res.pyramid.texture, m))
        .collect();
    let layout = |desc| cache.get_bind_group_layout(desc);

    let depth_group = device.create_bind_group(
        "sao linear depth",
        &layout(&pipelines.linear_depth_layout[usize::from(ms_depth)]),
        &BindGroupEntries::sequential((
            uniform.clone(),
            viewport.map_or(&depth.texture.default_view, |(c, _, _)| {
                &c.depth.default_view
            }),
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
    // The crop copies whichever normals the sampling pass would read.
    let sampled_normals = viewport.map_or(normal_view, |(c, _, _)| &c.normals.default_view);
    // Bent normals: the working pair (or the stand-ins), as the visibility's.
    let bent_read = |i: usize| {
        res.bent
            .as_ref()
            .map_or(&pipelines.unused_bent_src, |(w, _)| &w[i].default_view)
    };
    let bent_write = |i: usize| {
        res.bent
            .as_ref()
            .map_or(&pipelines.unused_bent_dst, |(w, _)| &w[i].default_view)
    };
    // Bevy's motion vectors (Rg16Float, uv now - uv before), when used.
    let motion = prepass
        .motion_vectors
        .as_ref()
        .filter(|_| sao.motion_vectors)
        .map(|m| &m.texture.default_view);
    if sao.motion_vectors && motion.is_none() {
        clear_output(&mut ctx, output_view);
        return;
    }
    // Sampling writes ao[0]; with a history it also reads this frame's
    // history texture and writes the other.
    let sample_group = match temporal {
        None => device.create_bind_group(
            "sao sampling",
            &layout(&pipelines.sample_ao_layout[usize::from(ms_normals)]),
            &BindGroupEntries::sequential((
                uniform.clone(),
                &res.pyramid.default_view,
                sampled_normals,
                &res.ao[0].default_view,
                bent_write(0),
            )),
        ),
        Some((_, parity, _, textures)) => device.create_bind_group(
            "sao sampling (temporal)",
            &layout(&pipelines.sample_ao_temporal_layout[usize::from(ms_normals)]),
            &BindGroupEntries::with_indices((
                (0, uniform.clone()),
                (1, &res.pyramid.default_view),
                (2, sampled_normals),
                (3, &res.ao[0].default_view),
                (4, bent_write(0)),
                (6, &textures[parity].1),
                (7, &textures[1 - parity].1),
                (8, motion.unwrap_or(&pipelines.unused_bent_src)),
            )),
        ),
    };
    let blur_group = |from: usize, to: usize| {
        device.create_bind_group(
            "sao bilateral blur",
            &layout(&pipelines.blur_layout),
            &BindGroupEntries::sequential((
                uniform.clone(),
                &res.ao[from].default_view,
                &res.ao[to].default_view,
                bent_read(from),
                bent_write(to),
                &pyramid_levels[d.level as usize],
            )),
        )
    };
    let blur_groups = d.blur.then(|| [blur_group(0, 1), blur_group(1, 0)]);
    let upsample_group = upsample.and(res.ao_full.as_ref()).map(|full| {
        let bent_full = res.bent.as_ref().and_then(|(_, f)| f.as_ref());
        device.create_bind_group(
            "sao upsample",
            &layout(&pipelines.upsample_layout),
            &BindGroupEntries::sequential((
                uniform.clone(),
                &res.pyramid.default_view,
                &res.ao[0].default_view,
                bent_read(0),
                &full.default_view,
                bent_full.map_or(&pipelines.unused_bent_dst, |b| &b.default_view),
            )),
        )
    });
    // The final visibility at the viewport's size.
    let result = res.ao_full.as_ref().unwrap_or(&res.ao[0]);
    let output_group = device.create_bind_group(
        "sao output",
        &layout(&pipelines.output_layout),
        &BindGroupEntries::single(&result.default_view),
    );

    let diagnostics = ctx.diagnostic_recorder();
    let diagnostics = diagnostics.as_deref();
    let span = diagnostics.time_span(ctx.command_encoder(), "sao");
    let encoder = ctx.command_encoder();
    encoder.push_debug_group("sao");
    if let Some((crop, pipeline, _)) = viewport {
        viewport::encode_crop(
            encoder,
            &device,
            pipeline,
            &layout(&pipelines.viewport.crop_layout),
            &crop.rect_buffer,
            &depth.texture.default_view,
            normal_view,
            (&crop.depth.default_view, &crop.normals.default_view),
        );
    }
    {
        let mut pass = encoder.begin_compute_pass(&ComputePassDescriptor {
            label: Some("sao"),
            timestamp_writes: None,
        });
        dispatch(&mut pass, linear_depth, &depth_group, d.size);
        for (m, group) in mip_groups.iter().enumerate() {
            dispatch(&mut pass, mip, group, level_size(d.size, m as u32 + 1));
        }
        // One sampling invocation per 2x2 quad of the working level.
        let quads = (d.work.0.div_ceil(2), d.work.1.div_ceil(2));
        dispatch(&mut pass, sample_ao, &sample_group, quads);
        if let Some([h, v]) = &blur_groups {
            dispatch(&mut pass, blur_h, h, d.work);
            dispatch(&mut pass, blur_v, v, d.work);
        }
        if let (Some(pipeline), Some(group)) = (upsample, &upsample_group) {
            dispatch(&mut pass, pipeline, group, d.size);
        }
    }
    if let Some((crop, _, pipeline)) = viewport {
        viewport::encode_place(
            encoder,
            &device,
            pipeline,
            &layout(&pipelines.viewport.place_layout),
            &crop.rect_buffer,
            crop.rect,
            &result.default_view,
            output_view,
        );
    } else {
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
    // This frame's history is written (extraction resets it otherwise).
    if let Some((frames, _, history, _)) = temporal {
        history.written.store(frames, Ordering::Release);
    }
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
