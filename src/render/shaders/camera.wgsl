// Shared by every pipeline: the camera uniform (group 0, binding 0).

struct Camera {
    view_proj: mat4x4<f32>,
    light: vec4<f32>,
};
@group(0) @binding(0) var<uniform> camera: Camera;
