//! The uniform block of one view, packed by `sao-core` from the settings,
//! the camera, the pass size and the camera's transform. Extraction calls
//! [`pack`] once per camera and frame; preparation only uploads the result.

use bevy::math::{DMat3, DMat4, Mat4};
use sao_core::uniforms::{Derived, derive};
use sao_core::{CameraConstants, DepthPrecision, NormalEncoding, SaoCamera, SaoSettings};

/// The uniform block for `settings` and `camera` at `size` (pixels), or why
/// there is none. With `normals`, the block also turns Bevy's world-space
/// normal prepass into view space with `world_from_view` (the camera's
/// global transform).
pub(crate) fn pack(
    settings: &SaoSettings,
    camera: &SaoCamera,
    size: (u32, u32),
    normals: bool,
    world_from_view: Mat4,
) -> Result<Derived, &'static str> {
    let cam = CameraConstants::new(camera, size.0, size.1);
    let mut derived = derive(
        settings,
        &cam,
        camera.near,
        size.0,
        size.1,
        if normals {
            NormalEncoding::Unorm
        } else {
            NormalEncoding::Signed
        },
        DepthPrecision::Float32,
    );
    if !derived.params.is_finite() {
        return Err("this camera, size and radius give constants outside f32's range (no AO)");
    }
    if normals {
        // Bevy's normal prepass is world space: to view space with the
        // inverse transpose of the world-to-view rotation.
        let world_to_view = world_from_view.as_dmat4().inverse();
        let m = DMat3::from_mat4(world_to_view).inverse().transpose();
        derived.params.normal_to_view = DMat4::from_mat3(m).to_cols_array().map(|x| x as f32);
        if !derived.params.is_finite() {
            return Err("the camera's transform is not invertible (no AO)");
        }
    }
    Ok(derived)
}
