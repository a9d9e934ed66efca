// Polylines (singular edges, streamlines, boundary crosses) as screen-space ribbons of constant pixel width: each
// segment is six vertices (two triangles) that all carry both endpoints; the shader moves each across the
// segment's projected direction. (Not instanced: instanced draws are very slow on software WebGL2.)

// (`camera` comes from camera.wgsl, prepended.)

struct SegmentIn {
    @location(0) a: vec3<f32>,
    @location(1) b: vec3<f32>,
    @location(2) color: vec3<f32>,
    // x: 0 at a, 1 at b; y: −1 or +1, the side of the ribbon.
    @location(3) end_side: vec2<f32>,
};

struct VertexOut {
    @builtin(position) clip: vec4<f32>,
    @location(0) color: vec3<f32>,
};

@vertex
fn vs_main(v: SegmentIn) -> VertexOut {
    let t = v.end_side.x;
    let side = v.end_side.y;
    let ca = camera.view_proj * vec4<f32>(v.a, 1.0);
    let cb = camera.view_proj * vec4<f32>(v.b, 1.0);
    let half_px = 0.5 * camera.viewport.z;
    var out: VertexOut;
    out.color = v.color;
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
