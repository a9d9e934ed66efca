//! The wgpu renderer of the browser demo (wasm32 only): WebGPU where the browser has an adapter, WebGL2 otherwise.
//!
//! It knows structures and quantities, not the solver: a triangle surface (`[9 n]` f32, three corners per
//! triangle), frame glyphs (`[13 n]` f32 per glyph: center xyz, the rotation's three columns, size), line
//! segments (`[12 n]` f32: endpoint a, colour a, endpoint b, colour b; drawn as screen-space ribbons, either over
//! everything or depth-tested on the surface), and coloured triangles (`[27 n]` f32: per corner position, normal,
//! colour) for sections and the descriptor function. All coordinates are world units, f32 at the GPU.

use wgpu::util::DeviceExt;

const GLYPH_STRIDE: usize = 13;
const LINE_STRIDE: usize = 12;
const COLORED_STRIDE: usize = 9;
/// Floats per ribbon vertex: endpoint a, endpoint b, colour, (end, side).
const RIBBON_VERTEX: usize = 11;
/// Ribbon width in pixels (singular edges, streamlines, crosses).
pub const RIBBON_PIXELS: f32 = 3.5;
const DEPTH_FORMAT: wgpu::TextureFormat = wgpu::TextureFormat::Depth32Float;

/// What the renderer draws with.
pub struct Renderer {
    device: wgpu::Device,
    queue: wgpu::Queue,
    surface: wgpu::Surface<'static>,
    config: wgpu::SurfaceConfiguration,
    depth: wgpu::TextureView,
    backend: &'static str,
    /// The adapter's name and driver as the browser reports them, and whether it renders in software.
    adapter_name: String,
    software: bool,
    camera_buffer: wgpu::Buffer,
    camera_group: wgpu::BindGroup,
    surface_pipeline: wgpu::RenderPipeline,
    line_pipeline: wgpu::RenderPipeline,
    surface_line_pipeline: wgpu::RenderPipeline,
    colored_pipeline: wgpu::RenderPipeline,
    cube: Vec<f32>,
    surface_mesh: Option<(wgpu::Buffer, u32)>,
    glyphs: Option<(wgpu::Buffer, u32)>,
    lines: Option<(wgpu::Buffer, u32)>,
    crosses: Option<(wgpu::Buffer, u32)>,
    section: Option<(wgpu::Buffer, u32)>,
    /// The checkerboard triangles (`[27 n]`: position, normal, parameter value per corner).
    checker: Option<(wgpu::Buffer, u32)>,
    checker_pipeline: wgpu::RenderPipeline,
    descriptor: Option<(wgpu::Buffer, u32)>,
    /// Streamlines as lit tubes (`[27 n]`), drawn with the lines layer.
    tubes: Option<(wgpu::Buffer, u32)>,
    /// The field's line integral convolution on the boundary (`[27 n]`), opaque, in place of the surface.
    lic: Option<(wgpu::Buffer, u32)>,
    /// Which structures are drawn.
    pub layers: Layers,
    /// While a clipping plane is on, the section replaces the boundary surface.
    pub clipping: bool,
    /// Whether a buffer changed since the last frame, and what else that frame was drawn with
    /// (see [`Renderer::render_if_changed`]).
    buffers_changed: bool,
    last_frame: Option<FrameInputs>,
}

/// Everything besides the buffers that decides a frame's pixels.
#[derive(Debug, Clone, Copy, PartialEq)]
struct FrameInputs {
    view_proj: [f32; 16],
    light: [f32; 3],
    layers: Layers,
    clipping: bool,
    size: (u32, u32),
}

/// The structures the renderer can show, each switched on or off.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Layers {
    pub surface: bool,
    pub glyphs: bool,
    pub lines: bool,
    pub crosses: bool,
    pub section: bool,
    pub descriptor: bool,
    /// The parameterization's checkerboard on the boundary and the section, in place of both.
    pub checker: bool,
    /// The line integral convolution of the field on the boundary, in place of the translucent surface.
    pub lic: bool,
}

impl Default for Layers {
    fn default() -> Self {
        Layers {
            surface: true,
            glyphs: true,
            lines: true,
            crosses: true,
            section: true,
            descriptor: true,
            checker: false,
            lic: false,
        }
    }
}

/// The 36 corners of a cube of half-size ½ (local position, axis index of the face).
fn cube_vertices() -> Vec<f32> {
    let mut v = Vec::with_capacity(36 * 4);
    for axis in 0..3 {
        for sign in [-0.5f32, 0.5] {
            let (u, w) = ((axis + 1) % 3, (axis + 2) % 3);
            let corner = |a: f32, b: f32| {
                let mut p = [0.0f32; 3];
                p[axis] = sign;
                p[u] = a;
                p[w] = b;
                p
            };
            let quad = [corner(-0.5, -0.5), corner(0.5, -0.5), corner(0.5, 0.5), corner(-0.5, 0.5)];
            for k in [0, 1, 2, 0, 2, 3] {
                v.extend_from_slice(&quad[k]);
                v.push(axis as f32);
            }
        }
    }
    v
}

/// Six ribbon vertices per segment (`[12 n]` in, `[66 n]` out): two triangles across the segment.
fn ribbon_vertices(segments: &[f32]) -> Vec<f32> {
    let mut out = Vec::with_capacity(segments.len() / LINE_STRIDE * 6 * RIBBON_VERTEX);
    for s in segments.chunks_exact(LINE_STRIDE) {
        let (a, ca, b, cb) = (&s[0..3], &s[3..6], &s[6..9], &s[9..12]);
        for (end, side) in [(0.0, -1.0), (1.0, -1.0), (1.0, 1.0), (0.0, -1.0), (1.0, 1.0), (0.0, 1.0)] {
            out.extend_from_slice(a);
            out.extend_from_slice(b);
            out.extend_from_slice(if end == 0.0 { ca } else { cb });
            out.extend_from_slice(&[end, side]);
        }
    }
    out
}

/// The cubes of glyph instances (`[13 n]` in) as lit coloured triangles (`[36 · 9 n]` out): faces coloured by the
/// local axis they are perpendicular to (x red, y green, z blue).
fn glyph_triangles(instances: &[f32], cube: &[f32]) -> Vec<f32> {
    const BASE: [[f32; 3]; 3] = [[0.86, 0.22, 0.2], [0.25, 0.7, 0.28], [0.22, 0.4, 0.9]];
    let mut out = Vec::with_capacity(instances.len() / GLYPH_STRIDE * 36 * COLORED_STRIDE);
    for g in instances.chunks_exact(GLYPH_STRIDE) {
        let center = glam::Vec3::new(g[0], g[1], g[2]);
        let frame = glam::Mat3::from_cols(
            glam::Vec3::new(g[3], g[4], g[5]),
            glam::Vec3::new(g[6], g[7], g[8]),
            glam::Vec3::new(g[9], g[10], g[11]),
        );
        let size = g[12];
        for v in cube.chunks_exact(4) {
            let local = glam::Vec3::new(v[0], v[1], v[2]);
            let axis = v[3] as usize;
            let mut n = glam::Vec3::ZERO;
            n[axis] = local[axis].signum();
            let p = center + frame * (local * size);
            let n = frame * n;
            out.extend_from_slice(&[p.x, p.y, p.z, n.x, n.y, n.z]);
            out.extend_from_slice(&BASE[axis.min(2)]);
        }
    }
    out
}

fn bytes(data: &[f32]) -> &[u8] {
    bytemuck::cast_slice(data)
}

fn depth_view(device: &wgpu::Device, width: u32, height: u32) -> wgpu::TextureView {
    device
        .create_texture(&wgpu::TextureDescriptor {
            label: Some("depth"),
            size: wgpu::Extent3d { width: width.max(1), height: height.max(1), depth_or_array_layers: 1 },
            mip_level_count: 1,
            sample_count: 1,
            dimension: wgpu::TextureDimension::D2,
            format: DEPTH_FORMAT,
            usage: wgpu::TextureUsages::RENDER_ATTACHMENT,
            view_formats: &[],
        })
        .create_view(&wgpu::TextureViewDescriptor::default())
}

impl Renderer {
    /// Sets up a renderer on `canvas`: WebGPU if the browser offers an adapter, WebGL2 otherwise.
    pub async fn new(canvas: web_sys::HtmlCanvasElement) -> Result<Renderer, String> {
        let (width, height) = (canvas.width().max(1), canvas.height().max(1));
        let mut descriptor = wgpu::InstanceDescriptor::new_without_display_handle();
        descriptor.backends = wgpu::Backends::BROWSER_WEBGPU | wgpu::Backends::GL;
        let instance = wgpu::util::new_instance_with_webgpu_detection(descriptor).await;
        let surface = instance
            .create_surface(wgpu::SurfaceTarget::Canvas(canvas))
            .map_err(|e| format!("cannot draw on the canvas: {e}"))?;
        let adapter = instance
            .request_adapter(&wgpu::RequestAdapterOptions {
                power_preference: wgpu::PowerPreference::HighPerformance,
                force_fallback_adapter: false,
                compatible_surface: Some(&surface),
                apply_limit_buckets: false,
            })
            .await
            .map_err(|e| format!("no graphics adapter (WebGPU or WebGL2): {e}"))?;
        let info = adapter.get_info();
        let backend = match info.backend {
            wgpu::Backend::BrowserWebGpu => "webgpu",
            _ => "webgl2",
        };
        let adapter_name = format!("{} {}", info.name, info.driver).trim().to_string();
        let lower = adapter_name.to_lowercase();
        let software = info.device_type == wgpu::DeviceType::Cpu
            || ["swiftshader", "llvmpipe", "software", "softpipe"].iter().any(|s| lower.contains(s));
        let (device, queue) = adapter
            .request_device(&wgpu::DeviceDescriptor {
                label: Some("crossframe"),
                required_limits: wgpu::Limits::downlevel_webgl2_defaults().using_resolution(adapter.limits()),
                ..Default::default()
            })
            .await
            .map_err(|e| format!("cannot open the graphics device: {e}"))?;
        let mut config = surface
            .get_default_config(&adapter, width, height)
            .ok_or_else(|| "the canvas surface is not supported by the adapter".to_string())?;
        // The same colours on both backends: the shaders write display values, so prefer a non-sRGB format
        // (WebGPU offers one first; WebGL2 lists its sRGB format first).
        if let Some(linear) = surface.get_capabilities(&adapter).formats.iter().find(|f| !f.is_srgb()) {
            config.format = *linear;
        }
        surface.configure(&device, &config);
        let depth = depth_view(&device, width, height);

        let camera_buffer = device.create_buffer(&wgpu::BufferDescriptor {
            label: Some("camera"),
            size: 96,
            usage: wgpu::BufferUsages::UNIFORM | wgpu::BufferUsages::COPY_DST,
            mapped_at_creation: false,
        });
        let camera_layout = device.create_bind_group_layout(&wgpu::BindGroupLayoutDescriptor {
            label: Some("camera"),
            entries: &[wgpu::BindGroupLayoutEntry {
                binding: 0,
                visibility: wgpu::ShaderStages::VERTEX,
                ty: wgpu::BindingType::Buffer {
                    ty: wgpu::BufferBindingType::Uniform,
                    has_dynamic_offset: false,
                    min_binding_size: None,
                },
                count: None,
            }],
        });
        let camera_group = device.create_bind_group(&wgpu::BindGroupDescriptor {
            label: Some("camera"),
            layout: &camera_layout,
            entries: &[wgpu::BindGroupEntry { binding: 0, resource: camera_buffer.as_entire_binding() }],
        });
        let layout = device.create_pipeline_layout(&wgpu::PipelineLayoutDescriptor {
            label: Some("crossframe"),
            bind_group_layouts: &[Some(&camera_layout)],
            immediate_size: 0,
        });
        let format = config.format;
        let pipeline = |label: &str,
                        source: &str,
                        buffers: &[Option<wgpu::VertexBufferLayout>],
                        topology: wgpu::PrimitiveTopology,
                        blend: Option<wgpu::BlendState>,
                        depth_write: bool,
                        depth_compare: wgpu::CompareFunction| {
            let module = device.create_shader_module(wgpu::ShaderModuleDescriptor {
                label: Some(label),
                source: wgpu::ShaderSource::Wgsl(source.into()),
            });
            device.create_render_pipeline(&wgpu::RenderPipelineDescriptor {
                label: Some(label),
                layout: Some(&layout),
                vertex: wgpu::VertexState {
                    module: &module,
                    entry_point: Some("vs_main"),
                    compilation_options: Default::default(),
                    buffers,
                },
                primitive: wgpu::PrimitiveState { topology, ..Default::default() },
                depth_stencil: Some(wgpu::DepthStencilState {
                    format: DEPTH_FORMAT,
                    depth_write_enabled: Some(depth_write),
                    depth_compare: Some(depth_compare),
                    stencil: Default::default(),
                    bias: Default::default(),
                }),
                multisample: Default::default(),
                fragment: Some(wgpu::FragmentState {
                    module: &module,
                    entry_point: Some("fs_main"),
                    compilation_options: Default::default(),
                    targets: &[Some(wgpu::ColorTargetState { format, blend, write_mask: wgpu::ColorWrites::ALL })],
                }),
                multiview_mask: None,
                cache: None,
            })
        };
        let surface_pipeline = pipeline(
            "surface",
            concat!(include_str!("shaders/camera.wgsl"), include_str!("shaders/surface.wgsl")),
            &[Some(wgpu::VertexBufferLayout {
                array_stride: 24,
                step_mode: wgpu::VertexStepMode::Vertex,
                attributes: &wgpu::vertex_attr_array![0 => Float32x3, 1 => Float32x3],
            })],
            wgpu::PrimitiveTopology::TriangleList,
            Some(wgpu::BlendState::ALPHA_BLENDING),
            // Writes depth, so that the crosses drawn on it are hidden behind its front.
            true,
            wgpu::CompareFunction::LessEqual,
        );
        let segment_layout = [Some(wgpu::VertexBufferLayout {
            array_stride: (RIBBON_VERTEX * 4) as u64,
            step_mode: wgpu::VertexStepMode::Vertex,
            attributes: &wgpu::vertex_attr_array![0 => Float32x3, 1 => Float32x3, 2 => Float32x3, 3 => Float32x2],
        })];
        let line_source = concat!(include_str!("shaders/camera.wgsl"), include_str!("shaders/line.wgsl"));
        let line_pipeline = pipeline(
            "lines",
            line_source,
            &segment_layout,
            wgpu::PrimitiveTopology::TriangleList,
            None,
            false,
            // Singular edges and streamlines run inside the volume: drawn over everything.
            wgpu::CompareFunction::Always,
        );
        let surface_line_pipeline = pipeline(
            "crosses",
            line_source,
            &segment_layout,
            wgpu::PrimitiveTopology::TriangleList,
            None,
            false,
            wgpu::CompareFunction::LessEqual,
        );
        // Opaque triangles, three vec3 a corner: position, normal, and a colour (mesh.wgsl) or a parameter value
        // (checker.wgsl).
        let triangle_layout = [Some(wgpu::VertexBufferLayout {
            array_stride: (COLORED_STRIDE * 4) as u64,
            step_mode: wgpu::VertexStepMode::Vertex,
            attributes: &wgpu::vertex_attr_array![0 => Float32x3, 1 => Float32x3, 2 => Float32x3],
        })];
        let opaque = |name: &str, source: &str| {
            pipeline(
                name,
                source,
                &triangle_layout,
                wgpu::PrimitiveTopology::TriangleList,
                None,
                true,
                wgpu::CompareFunction::LessEqual,
            )
        };
        let colored_pipeline =
            opaque("colored", concat!(include_str!("shaders/camera.wgsl"), include_str!("shaders/mesh.wgsl")));
        let checker_pipeline =
            opaque("checker", concat!(include_str!("shaders/camera.wgsl"), include_str!("shaders/checker.wgsl")));
        let cube = cube_vertices();
        Ok(Renderer {
            device,
            queue,
            surface,
            config,
            depth,
            backend,
            camera_buffer,
            camera_group,
            surface_pipeline,
            line_pipeline,
            surface_line_pipeline,
            colored_pipeline,
            cube,
            surface_mesh: None,
            glyphs: None,
            lines: None,
            crosses: None,
            section: None,
            checker: None,
            checker_pipeline,
            descriptor: None,
            tubes: None,
            lic: None,
            adapter_name,
            software,
            layers: Layers::default(),
            clipping: false,
            buffers_changed: true,
            last_frame: None,
        })
    }

    /// `"webgpu"` or `"webgl2"`.
    pub fn backend(&self) -> &'static str {
        self.backend
    }

    /// The adapter's name and driver, as the browser reports them (may be empty).
    pub fn adapter_name(&self) -> &str {
        &self.adapter_name
    }

    /// Whether the adapter renders in software (SwiftShader, llvmpipe, a CPU device): the page then draws fewer
    /// pixels.
    pub fn software(&self) -> bool {
        self.software
    }

    /// Follows a canvas size change (pixels).
    pub fn resize(&mut self, width: u32, height: u32) {
        let (width, height) = (width.max(1), height.max(1));
        if (width, height) == (self.config.width, self.config.height) {
            return;
        }
        self.config.width = width;
        self.config.height = height;
        self.surface.configure(&self.device, &self.config);
        self.depth = depth_view(&self.device, width, height);
    }

    /// Replaces a buffer's contents, reusing it when the size is unchanged (no allocation per frame).
    fn replace(&mut self, slot: &mut Option<(wgpu::Buffer, u32)>, label: &str, data: &[f32], count: u32) {
        self.buffers_changed = true;
        match slot {
            Some((buffer, n)) if buffer.size() == (data.len() * 4) as u64 && !data.is_empty() => {
                self.queue.write_buffer(buffer, 0, bytes(data));
                *n = count;
            }
            _ => *slot = self.upload(label, data).map(|b| (b, count)),
        }
    }

    fn upload(&self, label: &str, data: &[f32]) -> Option<wgpu::Buffer> {
        (!data.is_empty()).then(|| {
            self.device.create_buffer_init(&wgpu::util::BufferInitDescriptor {
                label: Some(label),
                contents: bytes(data),
                usage: wgpu::BufferUsages::VERTEX | wgpu::BufferUsages::COPY_DST,
            })
        })
    }

    /// The boundary surface: `[9 n]`, three corners per triangle (flat normals are computed here).
    pub fn set_surface(&mut self, triangles: &[f32]) {
        let mut v = Vec::with_capacity(triangles.len() * 2);
        for t in triangles.chunks_exact(9) {
            let a = glam::Vec3::new(t[0], t[1], t[2]);
            let b = glam::Vec3::new(t[3], t[4], t[5]);
            let c = glam::Vec3::new(t[6], t[7], t[8]);
            let n = (b - a).cross(c - a).normalize_or_zero();
            for p in [a, b, c] {
                v.extend_from_slice(&[p.x, p.y, p.z, n.x, n.y, n.z]);
            }
        }
        let mut slot = self.surface_mesh.take();
        self.replace(&mut slot, "surface", &v, (v.len() / 6) as u32);
        self.surface_mesh = slot;
    }

    /// Frame glyphs: `[13 n]` (center, the rotation's columns, size), drawn as coloured cubes.
    pub fn set_glyphs(&mut self, instances: &[f32]) {
        let triangles = glyph_triangles(instances, &self.cube);
        let mut slot = self.glyphs.take();
        self.replace(&mut slot, "glyphs", &triangles, (triangles.len() / COLORED_STRIDE) as u32);
        self.glyphs = slot;
    }

    /// Line segments drawn over everything: `[12 n]` (endpoint a, colour a, endpoint b, colour b).
    pub fn set_lines(&mut self, segments: &[f32]) {
        let vertices = ribbon_vertices(segments);
        let mut slot = self.lines.take();
        self.replace(&mut slot, "lines", &vertices, (vertices.len() / RIBBON_VERTEX) as u32);
        self.lines = slot;
    }

    /// Line segments on the surface, hidden behind its front (the boundary crosses): `[12 n]` as [`Self::set_lines`].
    pub fn set_crosses(&mut self, segments: &[f32]) {
        let vertices = ribbon_vertices(segments);
        let mut slot = self.crosses.take();
        self.replace(&mut slot, "crosses", &vertices, (vertices.len() / RIBBON_VERTEX) as u32);
        self.crosses = slot;
    }

    /// Opaque coloured triangles of the section: `[27 n]` (per corner: position, normal, colour).
    pub fn set_section(&mut self, triangles: &[f32]) {
        let mut slot = self.section.take();
        self.replace(&mut slot, "section", triangles, (triangles.len() / COLORED_STRIDE) as u32);
        self.section = slot;
    }

    /// The parameterization's checkerboard: `[27 n]` (per corner: position, normal, `(u, v, w)`).
    pub fn set_checker(&mut self, triangles: &[f32]) {
        let mut slot = self.checker.take();
        self.replace(&mut slot, "checker", triangles, (triangles.len() / COLORED_STRIDE) as u32);
        self.checker = slot;
    }

    /// Opaque coloured triangles of the descriptor glyph: `[27 n]` as [`Self::set_section`].
    pub fn set_descriptor(&mut self, triangles: &[f32]) {
        let mut slot = self.descriptor.take();
        self.replace(&mut slot, "descriptor", triangles, (triangles.len() / COLORED_STRIDE) as u32);
        self.descriptor = slot;
    }

    /// Streamlines as lit tubes: `[27 n]` as [`Self::set_section`].
    pub fn set_tubes(&mut self, triangles: &[f32]) {
        let mut slot = self.tubes.take();
        self.replace(&mut slot, "tubes", triangles, (triangles.len() / COLORED_STRIDE) as u32);
        self.tubes = slot;
    }

    /// The boundary's LIC texture as coloured triangles: `[27 n]` as [`Self::set_section`].
    pub fn set_lic(&mut self, triangles: &[f32]) {
        let mut slot = self.lic.take();
        self.replace(&mut slot, "lic", triangles, (triangles.len() / COLORED_STRIDE) as u32);
        self.lic = slot;
    }

    /// [`Renderer::render`] if the frame would differ from the last one drawn (a buffer, the camera, the light, a
    /// layer, the clip or the size changed); returns whether it drew. An unchanged canvas keeps its last frame.
    pub fn render_if_changed(&mut self, view_proj: &[f32; 16], light: [f32; 3]) -> Result<bool, String> {
        if !self.buffers_changed && self.last_frame == Some(self.frame_inputs(view_proj, light)) {
            return Ok(false);
        }
        self.render(view_proj, light)?;
        Ok(true)
    }

    fn frame_inputs(&self, view_proj: &[f32; 16], light: [f32; 3]) -> FrameInputs {
        FrameInputs {
            view_proj: *view_proj,
            light,
            layers: self.layers,
            clipping: self.clipping,
            size: (self.config.width, self.config.height),
        }
    }

    /// Draws one frame with the column-major `view_proj` matrix and a light direction.
    pub fn render(&mut self, view_proj: &[f32; 16], light: [f32; 3]) -> Result<(), String> {
        self.buffers_changed = false;
        self.last_frame = Some(self.frame_inputs(view_proj, light));
        let mut camera = [0.0f32; 24];
        camera[..16].copy_from_slice(view_proj);
        camera[16..19].copy_from_slice(&light);
        camera[20] = self.config.width as f32;
        camera[21] = self.config.height as f32;
        camera[22] = RIBBON_PIXELS;
        self.queue.write_buffer(&self.camera_buffer, 0, bytes(&camera));
        let frame = match self.surface.get_current_texture() {
            wgpu::CurrentSurfaceTexture::Success(t) | wgpu::CurrentSurfaceTexture::Suboptimal(t) => t,
            wgpu::CurrentSurfaceTexture::Outdated | wgpu::CurrentSurfaceTexture::Lost => {
                self.surface.configure(&self.device, &self.config);
                return Ok(());
            }
            _ => return Ok(()),
        };
        let view = frame.texture.create_view(&wgpu::TextureViewDescriptor::default());
        let mut encoder = self.device.create_command_encoder(&wgpu::CommandEncoderDescriptor { label: Some("frame") });
        {
            let mut pass = encoder.begin_render_pass(&wgpu::RenderPassDescriptor {
                label: Some("scene"),
                color_attachments: &[Some(wgpu::RenderPassColorAttachment {
                    view: &view,
                    depth_slice: None,
                    resolve_target: None,
                    ops: wgpu::Operations {
                        load: wgpu::LoadOp::Clear(wgpu::Color { r: 0.97, g: 0.97, b: 0.98, a: 1.0 }),
                        store: wgpu::StoreOp::Store,
                    },
                })],
                depth_stencil_attachment: Some(wgpu::RenderPassDepthStencilAttachment {
                    view: &self.depth,
                    depth_ops: Some(wgpu::Operations { load: wgpu::LoadOp::Clear(1.0), store: wgpu::StoreOp::Store }),
                    stencil_ops: None,
                }),
                timestamp_writes: None,
                occlusion_query_set: None,
                multiview_mask: None,
            });
            pass.set_bind_group(0, &self.camera_group, &[]);
            if let (Some((buffer, n)), true) = (&self.glyphs, self.layers.glyphs) {
                pass.set_pipeline(&self.colored_pipeline);
                pass.set_vertex_buffer(0, buffer.slice(..));
                pass.draw(0..*n, 0..1);
            }
            let checker = self.layers.checker && self.checker.is_some();
            if let (Some((buffer, n)), true) = (&self.checker, checker) {
                pass.set_pipeline(&self.checker_pipeline);
                pass.set_vertex_buffer(0, buffer.slice(..));
                pass.draw(0..*n, 0..1);
            }
            let section = self.layers.section && !checker;
            let lic = self.layers.lic && self.lic.is_some() && !checker;
            for (mesh, shown) in [
                (&self.section, section),
                (&self.descriptor, self.layers.descriptor),
                (&self.tubes, self.layers.lines),
                (&self.lic, lic),
            ] {
                if let (Some((buffer, n)), true) = (mesh, shown) {
                    pass.set_pipeline(&self.colored_pipeline);
                    pass.set_vertex_buffer(0, buffer.slice(..));
                    pass.draw(0..*n, 0..1);
                }
            }
            if let (Some((buffer, n)), true) =
                (&self.surface_mesh, self.layers.surface && !self.clipping && !checker && !lic)
            {
                pass.set_pipeline(&self.surface_pipeline);
                pass.set_vertex_buffer(0, buffer.slice(..));
                pass.draw(0..*n, 0..1);
            }
            if let (Some((buffer, n)), true) = (&self.crosses, self.layers.crosses) {
                pass.set_pipeline(&self.surface_line_pipeline);
                pass.set_vertex_buffer(0, buffer.slice(..));
                pass.draw(0..*n, 0..1);
            }
            if let (Some((buffer, n)), true) = (&self.lines, self.layers.lines) {
                pass.set_pipeline(&self.line_pipeline);
                pass.set_vertex_buffer(0, buffer.slice(..));
                pass.draw(0..*n, 0..1);
            }
        }
        self.queue.submit([encoder.finish()]);
        self.queue.present(frame);
        Ok(())
    }
}
