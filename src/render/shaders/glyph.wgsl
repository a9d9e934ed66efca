// Frame glyphs: unit cubes with faces coloured by local axis (x red, y green, z blue), rotated by the frame
// (columns = the frame's axes) and placed at a face node (paper Fig. 1, second row).

// (`camera` comes from camera.wgsl, prepended.)

struct VertexIn {
    @location(0) local: vec3<f32>,
    @location(1) axis: f32,
    @location(2) center: vec3<f32>,
    @location(3) col0: vec3<f32>,
    @location(4) col1: vec3<f32>,
    @location(5) col2: vec3<f32>,
    @location(6) size: f32,
};

struct VertexOut {
    @builtin(position) clip: vec4<f32>,
    @location(0) color: vec3<f32>,
};

@vertex
fn vs_main(v: VertexIn) -> VertexOut {
    let frame = mat3x3<f32>(v.col0, v.col1, v.col2);
    let world = v.center + frame * (v.local * v.size);
    // The face normal is the local axis the face is perpendicular to, signed.
    var n_local = vec3<f32>(0.0, 0.0, 0.0);
    var base = vec3<f32>(0.0, 0.0, 0.0);
    if (v.axis < 0.5) {
        n_local = vec3<f32>(sign(v.local.x), 0.0, 0.0);
        base = vec3<f32>(0.86, 0.22, 0.2);
    } else if (v.axis < 1.5) {
        n_local = vec3<f32>(0.0, sign(v.local.y), 0.0);
        base = vec3<f32>(0.25, 0.7, 0.28);
    } else {
        n_local = vec3<f32>(0.0, 0.0, sign(v.local.z));
        base = vec3<f32>(0.22, 0.4, 0.9);
    }
    let n = normalize(frame * n_local);
    let shade = 0.35 + 0.65 * abs(dot(n, normalize(camera.light.xyz)));
    var out: VertexOut;
    out.clip = camera.view_proj * vec4<f32>(world, 1.0);
    out.color = base * shade;
    return out;
}

@fragment
fn fs_main(v: VertexOut) -> @location(0) vec4<f32> {
    return vec4<f32>(v.color, 1.0);
}
