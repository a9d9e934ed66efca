// Opaque triangles with a colour per vertex, flat-lit: the clipped tet mesh's section coloured by the per-tet
// residual (paper Fig. 7) and the descriptor function of one face node (Fig. 2).

// (`camera` comes from camera.wgsl, prepended.)

struct VertexIn {
    @location(0) position: vec3<f32>,
    @location(1) normal: vec3<f32>,
    @location(2) color: vec3<f32>,
};

struct VertexOut {
    @builtin(position) clip: vec4<f32>,
    @location(0) color: vec3<f32>,
};

@vertex
fn vs_main(v: VertexIn) -> VertexOut {
    var out: VertexOut;
    out.clip = camera.view_proj * vec4<f32>(v.position, 1.0);
    let shade = 0.4 + 0.6 * abs(dot(normalize(v.normal), normalize(camera.light.xyz)));
    out.color = v.color * shade;
    return out;
}

@fragment
fn fs_main(v: VertexOut) -> @location(0) vec4<f32> {
    return vec4<f32>(v.color, 1.0);
}
