// Shared by every pipeline: the camera uniform (group 0, binding 0).

struct Camera {
    view_proj: mat4x4<f32>,
    // xyz: direction towards the light (world).
    light: vec4<f32>,
    // xy: the viewport in pixels; z: the ribbon width in pixels.
    viewport: vec4<f32>,
};
@group(0) @binding(0) var<uniform> camera: Camera;
