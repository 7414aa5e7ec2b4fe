//! Object-space ambient occlusion from per-vertex disks (work in progress: issue 7).
