//! `#[repr(C)]` uniform structs; keep in sync with `shaders/wgsl/runtime_types.wgsl`.

use aobake_shaders::AoParams;

/// Per-frame (and per-resolution-level) uniform. keep in sync with `Frame`.
#[repr(C)]
#[derive(Clone, Copy, Debug, bytemuck::Pod, bytemuck::Zeroable)]
pub(crate) struct FrameUniform {
    pub view_proj: [f32; 16],
    pub camera_pos: [f32; 4],
    pub camera_forward: [f32; 4],
    pub viewport: [f32; 4],
    pub full_size: [f32; 4],
    pub low_size: [f32; 4],
    pub light_dir: [f32; 4],
    pub light_color: [f32; 4],
    pub ambient: [f32; 4],
    pub albedo: [f32; 4],
    pub background: [f32; 4],
    pub params: AoParams,
    pub max_distance: f32,
    pub extension_cap: f32,
    pub low_scale: u32,
    pub flags: u32,
}

/// Per-instance uniform (dynamic offset). keep in sync with `Instance`.
#[repr(C)]
#[derive(Clone, Copy, Debug, bytemuck::Pod, bytemuck::Zeroable)]
pub(crate) struct InstanceUniform {
    pub model: [f32; 16],
    pub normal_matrix: [f32; 16],
    pub info: [u32; 4],
    pub scale: [f32; 4],
}

/// Stride of instance uniforms in their buffer (the dynamic-offset alignment).
pub(crate) const INSTANCE_STRIDE: u64 = 256;

/// `(w, h, 1/w, 1/h)`.
pub(crate) fn size4(w: u32, h: u32) -> [f32; 4] {
    [w as f32, h as f32, 1.0 / w as f32, 1.0 / h as f32]
}

#[cfg(test)]
mod tests {
    #[test]
    fn sizes_match_wgsl() {
        assert_eq!(size_of::<super::FrameUniform>(), 256);
        assert_eq!(size_of::<super::InstanceUniform>(), 160);
    }
}
