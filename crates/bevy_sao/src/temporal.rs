//! Temporal accumulation's frame planning (the sampling pass runs its
//! per-texel step, `temporal_step.wgsl`): from the camera's transform this
//! frame and the state the view keeps between frames ([`SaoHistory`]),
//! whether the history may be used (a cut, a settings, projection or size
//! change, or a frame whose sampling pass did not run resets it), which
//! history texture is read, this frame's spiral offsets and the
//! current-to-previous view matrix. The rules themselves (cuts, the settings
//! the history depends on, the per-frame offsets) are `sao_core::temporal`'s,
//! shared with the `sao` wgpu node.

use std::sync::atomic::Ordering;

use bevy::math::DMat4;
use sao_core::temporal::{camera_step, frame_offsets, history_key, is_cut};
use sao_core::uniforms::GpuParams;
use sao_core::{SaoCamera, SaoSettings};

use crate::view::{HistoryKey, SaoHistory};

/// Plans this frame for a view with `settings.temporal = Some(cap)`:
/// advances `history` and fills the block's temporal fields. `world_to_view`
/// is the camera's this frame.
pub(crate) fn plan(
    history: &mut SaoHistory,
    params: &mut GpuParams,
    settings: &SaoSettings,
    camera: &SaoCamera,
    size: (u32, u32),
    cap: u32,
    world_to_view: DMat4,
) {
    let motion = history.last_view.map(|last| last * world_to_view.inverse());
    // sao-core takes glam 0.34's matrix, Bevy has its own glam: by columns.
    let step = motion.map(|m| {
        let m = sao_core::glam::DMat4::from_cols_array(&m.to_cols_array());
        camera_step(m, settings.radius)
    });
    let jump = step.is_none_or(is_cut);
    let key = HistoryKey {
        settings: history_key(settings),
        camera: *camera,
        size,
    };
    let changed = history.key != Some(key);
    // The passes did not run last frame (pipelines not ready, no prepass):
    // the history texture this frame would read was never written.
    let missed = history.written.load(Ordering::Acquire) != history.frames;
    let reset = jump || changed || missed;
    history.frames = if reset { 1 } else { history.frames + 1 };
    history.parity = if history.frames == 1 {
        0
    } else {
        1 - history.parity
    };
    history.last_view = Some(world_to_view);
    history.key = Some(key);
    let (rotation, shift) = frame_offsets(u64::from(history.frames - 1), settings.samples);
    params.temporal_rotation = rotation as f32;
    params.temporal_shift = shift as f32;
    params.temporal_reset = if reset { 1.0 } else { 0.0 };
    params.temporal_cap = cap as f32;
    params.motion_scale = [0.0; 2];
    params.reprojection = motion
        .filter(|_| !reset)
        .unwrap_or(DMat4::IDENTITY)
        .to_cols_array()
        .map(|v| v as f32);
}
