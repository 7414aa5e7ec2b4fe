//! Temporal accumulation's frame rules, shared by every host of
//! `temporal_step.wgsl` (the `sao` node, `bevy_sao`): when a camera's motion is a
//! cut (the history is reset) or a standstill, which settings the history
//! depends on, and each accumulated frame's spiral rotation and radius shift.

use glam::DMat4;

use crate::SaoSettings;

/// A camera that moves more than this many radii between two frames, or
/// turns by more than [`JUMP_ANGLE`], is a cut: the history is reset.
pub const JUMP_RADII: f64 = 10.0;
/// Radians; see [`JUMP_RADII`].
pub const JUMP_ANGLE: f64 = 0.35;
/// A camera that moves less than this many radii and turns less than
/// [`STILL_ANGLE`] between two frames is still.
pub const STILL_RADII: f64 = 1e-4;
/// Radians; see [`STILL_RADII`].
pub const STILL_ANGLE: f64 = 1e-5;

/// (distance in radii, angle in radians) of the camera motion
/// `current_to_previous` (this frame's view space to the previous frame's);
/// NaN for a non-finite matrix. `radius` is the AO radius, world units.
pub fn camera_step(current_to_previous: DMat4, radius: f32) -> (f64, f64) {
    let m = current_to_previous;
    let moved = m.w_axis.truncate().length() / f64::from(radius);
    let cos = ((m.x_axis.x + m.y_axis.y + m.z_axis.z - 1.0) * 0.5).clamp(-1.0, 1.0);
    (moved, cos.acos())
}

/// Whether a [`camera_step`] is a cut (beyond [`JUMP_RADII`] or
/// [`JUMP_ANGLE`], or NaN): the history must not be reprojected.
pub fn is_cut((distance, angle): (f64, f64)) -> bool {
    !(distance <= JUMP_RADII && angle <= JUMP_ANGLE)
}

/// Whether a [`camera_step`] is small enough to count as standing still.
pub fn is_still((distance, angle): (f64, f64)) -> bool {
    distance <= STILL_RADII && angle <= STILL_ANGLE
}

/// The settings the history depends on: two settings with equal keys share
/// a history. A change of any other field (taps per frame, spiral turns,
/// the blur, which runs after accumulation) keeps it, so a still view may
/// spread its taps over frames ([`crate::SaoBudget::settings_with_history`]):
/// every `samples` and turn count estimates the same integral over the
/// disk, the per-frame rotation and radius shift making the mean over
/// frames unbiased.
pub fn history_key(s: &SaoSettings) -> SaoSettings {
    let d = SaoSettings::default();
    SaoSettings {
        samples: d.samples,
        spiral_turns: None,
        blur: d.blur,
        blur_radius: d.blur_radius,
        blur_stride: d.blur_stride,
        edge_sharpness: d.edge_sharpness,
        ..*s
    }
}

/// The spiral's rotation (turns) and radius shift (in alpha units, within
/// +-0.5 / `samples`) for the `frame`-th accumulated frame (0-based): the R2
/// low-discrepancy sequence (Roberts 2018), so any run of consecutive
/// frames covers rotations and radii evenly; frame 0 is the unrotated
/// spiral.
pub fn frame_offsets(frame: u64, samples: u32) -> (f64, f64) {
    const A1: f64 = 0.754_877_666_246_692_8; // 1 / g, g the plastic number
    const A2: f64 = 0.569_840_290_998_053_3; // 1 / g^2
    if frame == 0 {
        return (0.0, 0.0);
    }
    let k = (frame % (1 << 24)) as f64;
    let rotation = (k * A1).fract();
    let shift = ((k * A2).fract() - 0.5) / f64::from(samples.max(1));
    (rotation, shift)
}

#[cfg(test)]
mod tests {
    use super::*;
    use glam::DVec3;

    #[test]
    fn steps_cuts_and_standstills() {
        assert_eq!(camera_step(DMat4::IDENTITY, 1.0), (0.0, 0.0));
        assert!(is_still(camera_step(DMat4::IDENTITY, 1.0)));
        let moved = DMat4::from_translation(DVec3::new(0.0, 3.0, 4.0));
        let (d, a) = camera_step(moved, 0.5);
        assert!((d - 10.0).abs() < 1e-12 && a == 0.0);
        assert!(!is_cut((d, a)) && !is_still((d, a)));
        assert!(is_cut(camera_step(moved, 0.49)));
        let turned = DMat4::from_rotation_y(0.36);
        assert!((camera_step(turned, 1.0).1 - 0.36).abs() < 1e-9);
        assert!(is_cut(camera_step(turned, 1.0)));
        assert!(!is_cut(camera_step(DMat4::from_rotation_y(0.34), 1.0)));
        assert!(is_cut(camera_step(
            DMat4::from_translation(DVec3::NAN),
            1.0
        )));
    }

    #[test]
    fn history_key_ignores_only_what_accumulation_may_change() {
        let s = SaoSettings {
            radius: 2.0,
            ..Default::default()
        };
        let spread = SaoSettings {
            samples: 3,
            spiral_turns: Some(5),
            blur: false,
            ..s
        };
        assert_eq!(history_key(&s), history_key(&spread));
        let other = SaoSettings { radius: 2.5, ..s };
        assert_ne!(history_key(&s), history_key(&other));
    }

    #[test]
    fn frame_offsets_cover_the_turn_and_stay_within_a_tap() {
        assert_eq!(frame_offsets(0, 11), (0.0, 0.0));
        let mut bins = [0u32; 8];
        for f in 1..=800 {
            let (r, s) = frame_offsets(f, 11);
            assert!((0.0..1.0).contains(&r) && s.abs() <= 0.5 / 11.0);
            bins[(r * 8.0) as usize] += 1;
        }
        assert!(bins.iter().all(|&b| (90..=110).contains(&b)), "{bins:?}");
    }
}
