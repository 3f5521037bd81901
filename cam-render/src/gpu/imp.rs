use bytemuck::{Pod, Zeroable};
use glam::Vec3;
use wgpu::util::DeviceExt;

use crate::Camera;
use crate::camera::{CameraConfig, CameraModel, CameraPose};
use crate::error::{Error, Result};
use crate::frame::Frame;
use crate::scene::{GroundTexture, Scene, Shape};
use crate::texture::Texture;

#[repr(C)]
#[derive(Clone, Copy, Pod, Zeroable)]
struct Params {
    width: u32,
    height: u32,
    n_cams: u32,
    tex_n: u32,
    focal: f32,
    near: f32,
    far: f32,
    tex_period: f32,
    tex_levels: u32,
    _pad: [u32; 3],
}

#[repr(C)]
#[derive(Clone, Copy, Pod, Zeroable)]
struct GpuCam {
    pos: [f32; 4],
    r0: [f32; 4],
    r1: [f32; 4],
    r2: [f32; 4],
    light: [f32; 4],
    sky_h: [f32; 4],
    sky_z: [f32; 4],
    prims: [u32; 4],
}

#[repr(C)]
#[derive(Clone, Copy, Pod, Zeroable)]
struct GpuPrim {
    info: [u32; 4],
    a: [f32; 4],
    b: [f32; 4],
    c: [f32; 4],
    d: [f32; 4],
    e: [f32; 4],
}

fn v4(v: Vec3, w: f32) -> [f32; 4] {
    [v.x, v.y, v.z, w]
}

fn gpu_err(what: &str, e: impl std::fmt::Display) -> Error {
    Error::Gpu(format!("{what}: {e}"))
}

/// Buffers sized for a batch; grown when a larger batch comes.
struct Buffers {
    cams: wgpu::Buffer,
    prims: wgpu::Buffer,
    color: wgpu::Buffer,
    depth: wgpu::Buffer,
    readback: wgpu::Buffer,
    bind: wgpu::BindGroup,
    max_cams: usize,
    max_prims: usize,
}

/// The GPU backend. It renders the same scene as [`crate::CpuRenderer`] into the same
/// [`Frame`], and [`WgpuRenderer::render_batch`] renders many cameras (a batch of
/// environments) in one submission: the frames are tiles of one atlas buffer, read back once.
///
/// It runs headless on any Vulkan or GL adapter, including Mesa's software drivers
/// (lavapipe, llvmpipe) on machines without a GPU.
pub struct WgpuRenderer {
    model: CameraModel,
    device: wgpu::Device,
    queue: wgpu::Queue,
    pipeline: wgpu::ComputePipeline,
    layout: wgpu::BindGroupLayout,
    params: wgpu::Buffer,
    texture: wgpu::Buffer,
    tex: Texture,
    ground: GroundTexture,
    buffers: Option<Buffers>,
    adapter_info: String,
    // Staging vectors reused between batches.
    cam_data: Vec<GpuCam>,
    prim_data: Vec<GpuPrim>,
}

impl std::fmt::Debug for WgpuRenderer {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("WgpuRenderer")
            .field("adapter", &self.adapter_info)
            .field("model", &self.model)
            .finish()
    }
}

fn texture_words(tex: &Texture) -> Vec<u32> {
    (0..tex.levels())
        .flat_map(|l| {
            tex.level(l)
                .iter()
                .map(|c| c[0] as u32 | (c[1] as u32) << 8 | (c[2] as u32) << 16)
        })
        .collect()
}

impl WgpuRenderer {
    /// Opens the first Vulkan or GL adapter (hardware or software) and builds the pipeline.
    /// Supersampling is not supported by this backend (`supersample` must be 1).
    pub fn new(config: CameraConfig, ground: GroundTexture) -> Result<Self> {
        let model = CameraModel::new(config)?;
        if config.supersample != 1 {
            return Err(Error::Invalid {
                name: "camera.supersample",
                reason: "the wgpu backend renders without supersampling".into(),
            });
        }
        let mut desc = wgpu::InstanceDescriptor::new_without_display_handle_from_env();
        if desc.backends.is_empty() {
            desc.backends = wgpu::Backends::VULKAN | wgpu::Backends::GL;
        }
        let instance = wgpu::Instance::new(desc);
        let adapter = pollster::block_on(instance.request_adapter(&wgpu::RequestAdapterOptions {
            power_preference: wgpu::PowerPreference::HighPerformance,
            force_fallback_adapter: false,
            compatible_surface: None,
            ..Default::default()
        }))
        .map_err(|e| {
            gpu_err(
                "no GPU adapter (install Mesa's Vulkan driver for a software one)",
                e,
            )
        })?;
        let info = adapter.get_info();
        let adapter_info = format!("{} ({:?}, {:?})", info.name, info.backend, info.device_type);
        let (device, queue) = pollster::block_on(adapter.request_device(&wgpu::DeviceDescriptor {
            label: Some("cam-render"),
            required_limits: adapter.limits(),
            ..Default::default()
        }))
        .map_err(|e| gpu_err("cannot open the device", e))?;
        let shader = device.create_shader_module(wgpu::ShaderModuleDescriptor {
            label: Some("raycast"),
            source: wgpu::ShaderSource::Wgsl(include_str!("raycast.wgsl").into()),
        });
        let entry = |binding: u32, ty: wgpu::BufferBindingType| wgpu::BindGroupLayoutEntry {
            binding,
            visibility: wgpu::ShaderStages::COMPUTE,
            ty: wgpu::BindingType::Buffer {
                ty,
                has_dynamic_offset: false,
                min_binding_size: None,
            },
            count: None,
        };
        let ro = wgpu::BufferBindingType::Storage { read_only: true };
        let rw = wgpu::BufferBindingType::Storage { read_only: false };
        let layout = device.create_bind_group_layout(&wgpu::BindGroupLayoutDescriptor {
            label: Some("raycast"),
            entries: &[
                entry(0, wgpu::BufferBindingType::Uniform),
                entry(1, ro),
                entry(2, ro),
                entry(3, ro),
                entry(4, rw),
                entry(5, rw),
            ],
        });
        let pipeline_layout = device.create_pipeline_layout(&wgpu::PipelineLayoutDescriptor {
            label: Some("raycast"),
            bind_group_layouts: &[Some(&layout)],
            immediate_size: 0,
        });
        let pipeline = device.create_compute_pipeline(&wgpu::ComputePipelineDescriptor {
            label: Some("raycast"),
            layout: Some(&pipeline_layout),
            module: &shader,
            entry_point: Some("main"),
            compilation_options: Default::default(),
            cache: None,
        });
        let params = device.create_buffer(&wgpu::BufferDescriptor {
            label: Some("params"),
            size: size_of::<Params>() as u64,
            usage: wgpu::BufferUsages::UNIFORM | wgpu::BufferUsages::COPY_DST,
            mapped_at_creation: false,
        });
        let tex = Texture::new(&ground);
        let texture = device.create_buffer_init(&wgpu::util::BufferInitDescriptor {
            label: Some("ground texture"),
            contents: bytemuck::cast_slice(&texture_words(&tex)),
            usage: wgpu::BufferUsages::STORAGE | wgpu::BufferUsages::COPY_DST,
        });
        Ok(Self {
            model,
            device,
            queue,
            pipeline,
            layout,
            params,
            texture,
            tex,
            ground,
            buffers: None,
            adapter_info,
            cam_data: Vec::new(),
            prim_data: Vec::new(),
        })
    }

    /// The adapter in use (name, backend, type), e.g. `llvmpipe (Vulkan, Cpu)`.
    pub fn adapter(&self) -> &str {
        &self.adapter_info
    }

    /// Rebuilds the ground texture (a new seed or kind).
    pub fn set_ground(&mut self, ground: GroundTexture) {
        if ground != self.ground {
            self.tex = Texture::new(&ground);
            self.texture = self
                .device
                .create_buffer_init(&wgpu::util::BufferInitDescriptor {
                    label: Some("ground texture"),
                    contents: bytemuck::cast_slice(&texture_words(&self.tex)),
                    usage: wgpu::BufferUsages::STORAGE | wgpu::BufferUsages::COPY_DST,
                });
            self.ground = ground;
            self.buffers = None;
        }
    }

    fn ensure_buffers(&mut self, n_cams: usize, n_prims: usize) {
        if let Some(b) = &self.buffers
            && b.max_cams >= n_cams
            && b.max_prims >= n_prims
        {
            return;
        }
        let max_cams = n_cams.next_power_of_two();
        let max_prims = n_prims.max(1).next_power_of_two();
        let (w, h) = (
            self.model.config.width as u64,
            self.model.config.height as u64,
        );
        let pixels = w * h * max_cams as u64;
        let storage = |label, size: u64, extra: wgpu::BufferUsages| {
            self.device.create_buffer(&wgpu::BufferDescriptor {
                label: Some(label),
                size,
                usage: wgpu::BufferUsages::STORAGE | extra,
                mapped_at_creation: false,
            })
        };
        let cams = storage(
            "cams",
            (max_cams * size_of::<GpuCam>()) as u64,
            wgpu::BufferUsages::COPY_DST,
        );
        let prims = storage(
            "prims",
            (max_prims * size_of::<GpuPrim>()) as u64,
            wgpu::BufferUsages::COPY_DST,
        );
        let color = storage("atlas colour", 4 * pixels, wgpu::BufferUsages::COPY_SRC);
        let depth = storage("atlas depth", 4 * pixels, wgpu::BufferUsages::COPY_SRC);
        let readback = self.device.create_buffer(&wgpu::BufferDescriptor {
            label: Some("readback"),
            size: 8 * pixels,
            usage: wgpu::BufferUsages::MAP_READ | wgpu::BufferUsages::COPY_DST,
            mapped_at_creation: false,
        });
        let bind = self.device.create_bind_group(&wgpu::BindGroupDescriptor {
            label: Some("raycast"),
            layout: &self.layout,
            entries: &[
                wgpu::BindGroupEntry {
                    binding: 0,
                    resource: self.params.as_entire_binding(),
                },
                wgpu::BindGroupEntry {
                    binding: 1,
                    resource: cams.as_entire_binding(),
                },
                wgpu::BindGroupEntry {
                    binding: 2,
                    resource: prims.as_entire_binding(),
                },
                wgpu::BindGroupEntry {
                    binding: 3,
                    resource: self.texture.as_entire_binding(),
                },
                wgpu::BindGroupEntry {
                    binding: 4,
                    resource: color.as_entire_binding(),
                },
                wgpu::BindGroupEntry {
                    binding: 5,
                    resource: depth.as_entire_binding(),
                },
            ],
        });
        self.buffers = Some(Buffers {
            cams,
            prims,
            color,
            depth,
            readback,
            bind,
            max_cams,
            max_prims,
        });
    }

    /// Renders every `(scene, pose)` view into the frame of the same index, in one compute
    /// dispatch and one readback.
    pub fn render_batch(
        &mut self,
        views: &[(&Scene, CameraPose)],
        frames: &mut [Frame],
    ) -> Result<()> {
        let cfg = self.model.config;
        if views.len() != frames.len() {
            return Err(Error::Invalid {
                name: "frames",
                reason: format!("{} views but {} frames", views.len(), frames.len()),
            });
        }
        if views.is_empty() {
            return Ok(());
        }
        for f in frames.iter() {
            if f.width != cfg.width || f.height != cfg.height {
                return Err(Error::FrameSize {
                    got_w: f.width,
                    got_h: f.height,
                    want_w: cfg.width,
                    want_h: cfg.height,
                });
            }
        }
        self.cam_data.clear();
        self.prim_data.clear();
        for (scene, pose) in views {
            pose.validate()?;
            scene.validate()?;
            let l = &scene.light;
            let light = Vec3::from(l.direction).normalize_or_zero();
            let first = self.prim_data.len() as u32;
            for p in &scene.primitives {
                let color =
                    p.color[0] as u32 | (p.color[1] as u32) << 8 | (p.color[2] as u32) << 16;
                let z = [0.0; 4];
                let (kind, a, b, c, d, e) = match p.shape {
                    Shape::Sphere { center, radius } => (0, v4(center, radius), z, z, z, z),
                    Shape::Capsule { a, b, radius } => (1, v4(a, radius), v4(b, 0.0), z, z, z),
                    Shape::Cuboid {
                        center,
                        half_extents,
                        rotation,
                    } => (
                        2,
                        v4(center, 0.0),
                        v4(half_extents, 0.0),
                        v4(rotation.x_axis, 0.0),
                        v4(rotation.y_axis, 0.0),
                        v4(rotation.z_axis, 0.0),
                    ),
                };
                self.prim_data.push(GpuPrim {
                    info: [kind, color, p.target as u32, 0],
                    a,
                    b,
                    c,
                    d,
                    e,
                });
            }
            let r = pose.rotation;
            let sky = |c: [u8; 3]| [c[0] as f32, c[1] as f32, c[2] as f32, 0.0];
            self.cam_data.push(GpuCam {
                pos: v4(pose.position, l.ambient + l.intensity * light.z.max(0.0)),
                r0: v4(r.x_axis, l.ambient),
                r1: v4(r.y_axis, l.intensity),
                r2: v4(r.z_axis, 0.0),
                light: v4(light, 0.0),
                sky_h: sky(scene.sky.horizon),
                sky_z: sky(scene.sky.zenith),
                prims: [first, scene.primitives.len() as u32, 0, 0],
            });
        }
        let n = views.len();
        let n_prims = self.prim_data.len();
        self.ensure_buffers(n, n_prims);
        let b = self
            .buffers
            .as_ref()
            .ok_or_else(|| Error::Gpu("buffers missing".into()))?;
        let params = Params {
            width: cfg.width,
            height: cfg.height,
            n_cams: n as u32,
            tex_n: self.tex.size(0) as u32,
            focal: self.model.focal,
            near: cfg.near,
            far: cfg.far,
            tex_period: self.tex.period,
            tex_levels: self.tex.levels() as u32,
            _pad: [0; 3],
        };
        self.queue
            .write_buffer(&self.params, 0, bytemuck::bytes_of(&params));
        self.queue
            .write_buffer(&b.cams, 0, bytemuck::cast_slice(&self.cam_data));
        if n_prims > 0 {
            self.queue
                .write_buffer(&b.prims, 0, bytemuck::cast_slice(&self.prim_data));
        }
        let pixels = (cfg.width * cfg.height) as u64 * n as u64;
        let mut enc = self
            .device
            .create_command_encoder(&wgpu::CommandEncoderDescriptor {
                label: Some("raycast"),
            });
        {
            let mut pass = enc.begin_compute_pass(&wgpu::ComputePassDescriptor {
                label: Some("raycast"),
                timestamp_writes: None,
            });
            pass.set_pipeline(&self.pipeline);
            pass.set_bind_group(0, &b.bind, &[]);
            pass.dispatch_workgroups(cfg.width.div_ceil(8), cfg.height.div_ceil(8), n as u32);
        }
        enc.copy_buffer_to_buffer(&b.color, 0, &b.readback, 0, 4 * pixels);
        enc.copy_buffer_to_buffer(&b.depth, 0, &b.readback, 4 * pixels, 4 * pixels);
        self.queue.submit([enc.finish()]);
        let slice = b.readback.slice(..8 * pixels);
        let (tx, rx) = std::sync::mpsc::channel();
        slice.map_async(wgpu::MapMode::Read, move |r| {
            let _ = tx.send(r);
        });
        self.device
            .poll(wgpu::PollType::wait_indefinitely())
            .map_err(|e| gpu_err("device poll", e))?;
        rx.recv()
            .map_err(|e| gpu_err("readback", e))?
            .map_err(|e| gpu_err("readback", e))?;
        {
            let data = slice
                .get_mapped_range()
                .map_err(|e| gpu_err("readback", e))?;
            let words: &[u32] = bytemuck::cast_slice(&data);
            let (colors, depths) = words.split_at(pixels as usize);
            let per = (cfg.width * cfg.height) as usize;
            for (k, frame) in frames.iter_mut().enumerate() {
                let c = &colors[k * per..(k + 1) * per];
                let d = &depths[k * per..(k + 1) * per];
                for (q, (&word, &dw)) in c.iter().zip(d).enumerate() {
                    frame.rgb[3 * q] = (word & 0xff) as u8;
                    frame.rgb[3 * q + 1] = ((word >> 8) & 0xff) as u8;
                    frame.rgb[3 * q + 2] = ((word >> 16) & 0xff) as u8;
                    frame.mask[q] = (word >> 24) as u8;
                    frame.depth[q] = f32::from_bits(dw);
                }
                frame.update_target_stats();
                let (scene, pose) = &views[k];
                // Unoccluded size: every primitive is drawn in one pass, so a target-only
                // ray cast on the CPU (only when something else could occlude the target).
                frame.unoccluded_pixels = if scene.primitives.iter().all(|p| p.target) {
                    frame.target_pixels
                } else {
                    crate::cpu::unoccluded_target_pixels(&self.model, scene, pose)
                };
            }
        }
        b.readback.unmap();
        Ok(())
    }
}

impl Camera for WgpuRenderer {
    fn model(&self) -> &CameraModel {
        &self.model
    }

    fn render(&mut self, scene: &Scene, pose: &CameraPose, frame: &mut Frame) -> Result<()> {
        self.render_batch(&[(scene, *pose)], std::slice::from_mut(frame))
    }

    fn set_ground(&mut self, ground: GroundTexture) -> Result<()> {
        WgpuRenderer::set_ground(self, ground);
        Ok(())
    }
}
