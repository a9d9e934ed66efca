// Polylines (singular edges, streamlines, boundary crosses) as screen-space ribbons of constant pixel width: each
// segment is one instance, expanded here into a quad (two triangles) across its projected direction.

// (`camera` comes from camera.wgsl, prepended.)

struct SegmentIn {
    @builtin(vertex_index) corner: u32,
    @location(0) a: vec3<f32>,
    @location(1) color_a: vec3<f32>,
    @location(2) b: vec3<f32>,
    @location(3) color_b: vec3<f32>,
};

struct VertexOut {
    @builtin(position) clip: vec4<f32>,
    @location(0) color: vec3<f32>,
};

@vertex
fn vs_main(v: SegmentIn) -> VertexOut {
    // Corners 0..5: (end, side) of the two triangles (0,-)(1,-)(1,+) and (0,-)(1,+)(0,+).
    var ends = array<f32, 6>(0.0, 1.0, 1.0, 0.0, 1.0, 0.0);
    var sides = array<f32, 6>(-1.0, -1.0, 1.0, -1.0, 1.0, 1.0);
    let t = ends[v.corner];
    let side = sides[v.corner];
    let ca = camera.view_proj * vec4<f32>(v.a, 1.0);
    let cb = camera.view_proj * vec4<f32>(v.b, 1.0);
    let half_px = 0.5 * camera.viewport.z;
    var out: VertexOut;
    out.color = mix(v.color_a, v.color_b, t);
    if (ca.w <= 1e-6 || cb.w <= 1e-6) {
        // Behind the eye: a degenerate quad.
        out.clip = vec4<f32>(0.0, 0.0, 2.0, 1.0);
        return out;
    }
    let sa = ca.xy / ca.w * camera.viewport.xy;
    let sb = cb.xy / cb.w * camera.viewport.xy;
    var d = sb - sa;
    if (dot(d, d) < 1e-12) {
        d = vec2<f32>(1.0, 0.0);
    }
    let n = normalize(vec2<f32>(-d.y, d.x));
    let c = mix(ca, cb, t);
    // Pixels to clip space: 2 clip units span the viewport.
    let offset = n * side * half_px * 2.0 / camera.viewport.xy;
    out.clip = vec4<f32>(c.xy + offset * c.w, c.z, c.w);
    return out;
}

@fragment
fn fs_main(v: VertexOut) -> @location(0) vec4<f32> {
    return vec4<f32>(v.color, 1.0);
}
