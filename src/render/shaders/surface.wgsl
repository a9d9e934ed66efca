// The boundary surface, flat-shaded, drawn translucent over the glyphs.

// (`camera` comes from camera.wgsl, prepended.)

struct VertexIn {
    @location(0) position: vec3<f32>,
    @location(1) normal: vec3<f32>,
};

struct VertexOut {
    @builtin(position) clip: vec4<f32>,
    @location(0) shade: f32,
};

@vertex
fn vs_main(v: VertexIn) -> VertexOut {
    var out: VertexOut;
    out.clip = camera.view_proj * vec4<f32>(v.position, 1.0);
    out.shade = 0.45 + 0.55 * abs(dot(normalize(v.normal), normalize(camera.light.xyz)));
    return out;
}

@fragment
fn fs_main(v: VertexOut) -> @location(0) vec4<f32> {
    return vec4<f32>(vec3<f32>(0.82, 0.84, 0.88) * v.shade, 0.22);
}
