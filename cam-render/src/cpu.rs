//! [`CpuRenderer`]: a per-pixel ray caster with screen-space culling, for small images.

use glam::Vec3;

use crate::Camera;
use crate::camera::{CameraConfig, CameraModel, CameraPose};
use crate::error::{Error, Result};
use crate::frame::Frame;
use crate::scene::{GroundTexture, Primitive, Scene};
use crate::texture::{Texture, floor_i32};

/// The default backend: deterministic, allocation-free per frame, one core.
///
/// Each frame: the ground plane and the sky are cast analytically for every pixel (the
/// ground texture's mip level is chosen per row from the depth); then every primitive is
/// intersected only over the pixels of its projected bounding box, with the depth buffer as
/// the ray's far limit, so the nearest surface wins and the mask records whether it is the
/// target's.
#[derive(Debug, Clone)]
pub struct CpuRenderer {
    model: CameraModel,
    texture: Texture,
    ground: GroundTexture,
    /// The texture's mip levels pre-multiplied by the ground's shading, for `shade_key`.
    shaded: Vec<Vec<[u8; 4]>>,
    shade_key: Option<u32>,
    /// Internal (supersampled) resolution and its scratch frame.
    iw: u32,
    ih: u32,
    scratch: Option<Frame>,
    /// Camera-frame ray slopes per internal column and row.
    col: Vec<f32>,
    row: Vec<f32>,
}

impl CpuRenderer {
    /// A renderer for `config` whose ground texture is built from `ground`.
    pub fn new(config: CameraConfig, ground: GroundTexture) -> Result<Self> {
        let model = CameraModel::new(config)?;
        let ss = config.supersample;
        let (iw, ih) = (config.width * ss, config.height * ss);
        let f = model.focal * ss as f32;
        let (cx, cy) = (0.5 * iw as f32, 0.5 * ih as f32);
        let col = (0..iw).map(|i| (i as f32 + 0.5 - cx) / f).collect();
        let row = (0..ih).map(|j| (j as f32 + 0.5 - cy) / f).collect();
        let texture = Texture::new(&ground);
        Ok(Self {
            model,
            shaded: Vec::new(),
            shade_key: None,
            texture,
            ground,
            iw,
            ih,
            scratch: (ss > 1).then(|| Frame::new(iw, ih)),
            col,
            row,
        })
    }

    /// Rebuilds the ground texture (a new seed or kind).
    pub fn set_ground(&mut self, ground: GroundTexture) {
        if ground != self.ground {
            self.texture = Texture::new(&ground);
            self.ground = ground;
            self.shade_key = None;
        }
    }

    fn ensure_shaded(&mut self, factor: f32) {
        let key = factor.to_bits();
        if self.shade_key == Some(key) {
            return;
        }
        self.shaded = (0..self.texture.levels())
            .map(|l| {
                self.texture
                    .level(l)
                    .iter()
                    .map(|c| {
                        let [r, g, b] = c.map(|v| (v as f32 * factor).min(255.0) as u8);
                        [r, g, b, 0]
                    })
                    .collect()
            })
            .collect();
        self.shade_key = Some(key);
    }

    fn render_internal(&self, scene: &Scene, pose: &CameraPose, buf: &mut Frame) {
        let (w, h) = (self.iw as usize, self.ih as usize);
        let r = pose.rotation;
        let (r0, r1, r2) = (r.x_axis, r.y_axis, r.z_axis);
        let o = pose.position;
        let cfg = &self.model.config;
        let far = cfg.far;
        let light = Vec3::from(scene.light.direction).normalize_or_zero();
        let (sky_h, sky_z) = (
            scene.sky.horizon.map(f32::from),
            scene.sky.zenith.map(f32::from),
        );
        let f_int = self.model.focal * cfg.supersample as f32;
        // Background: ground plane z = 0 below the horizon, sky above.
        for j in 0..h {
            let base = r1 * self.row[j] + r2;
            // Mip level of this row from the depth at its centre.
            let dc = base + r0 * self.col[w / 2];
            let level = if o.z > 0.0 && dc.z < 0.0 {
                let t = -o.z / dc.z;
                let len = dc.length();
                let grazing = (-dc.z / len).max(0.05);
                self.texture.level_for(t * len / f_int / grazing.sqrt())
            } else {
                0
            };
            let tex = &self.shaded[level][..];
            let n = self.texture.size(level);
            let scale = n as f32 / self.texture.period;
            let wrap = n as i32 - 1;
            let rgb = &mut buf.rgb[3 * j * w..3 * (j + 1) * w];
            let depth = &mut buf.depth[j * w..(j + 1) * w];
            buf.mask[j * w..(j + 1) * w].fill(0);
            let cols = &self.col[..w];
            for ((px, dep), &cx) in rgb.chunks_exact_mut(3).zip(depth.iter_mut()).zip(cols) {
                let d = base + r0 * cx;
                // Ground hit at depth t = -o.z / d.z (one division), sky otherwise.
                let inv = 1.0 / d.z;
                let t = -o.z * inv;
                if t > 0.0 && t < far {
                    let ti = floor_i32((o.x + t * d.x) * scale) & wrap;
                    let tj = floor_i32((o.y + t * d.y) * scale) & wrap;
                    let c = tex[(tj * n as i32 + ti) as usize];
                    px.copy_from_slice(&c[..3]);
                    *dep = t;
                } else {
                    let e = (d.z / d.length()).clamp(0.0, 1.0);
                    let c = [0, 1, 2].map(|q| (sky_h[q] + (sky_z[q] - sky_h[q]) * e) as u8);
                    px.copy_from_slice(&c);
                    *dep = far;
                }
            }
        }
        // Primitives, each over its projected bounding box.
        let (amb, dif) = (scene.light.ambient, scene.light.intensity);
        for p in &scene.primitives {
            let Some((i0, i1, j0, j1)) = self.screen_rect(p, pose, f_int) else {
                continue;
            };
            let prepared = p.shape.prepare(o);
            for j in j0..=j1 {
                let base = r1 * self.row[j] + r2;
                let row = j * w;
                for i in i0..=i1 {
                    let k = row + i;
                    let d = base + r0 * self.col[i];
                    if let Some((t, n)) = prepared.intersect(d, cfg.near, buf.depth[k]) {
                        let s = amb + dif * n.dot(light).max(0.0);
                        buf.depth[k] = t;
                        buf.mask[k] = p.target as u8;
                        let c = p.color.map(|v| (v as f32 * s).min(255.0) as u8);
                        buf.rgb[3 * k..3 * k + 3].copy_from_slice(&c);
                    }
                }
            }
        }
    }

    /// The inclusive pixel rectangle `(i0, i1, j0, j1)` that can show `p`, or `None`.
    fn screen_rect(
        &self,
        p: &Primitive,
        pose: &CameraPose,
        f: f32,
    ) -> Option<(usize, usize, usize, usize)> {
        let (c, r) = p.shape.bounding_sphere();
        let pc = pose.rotation.transpose() * (c - pose.position);
        let near = self.model.config.near;
        let (w, h) = (self.iw as usize, self.ih as usize);
        if pc.z + r < near {
            return None;
        }
        if pc.z - r < near {
            return Some((0, w - 1, 0, h - 1));
        }
        let (zn, zf) = (pc.z - r, pc.z + r);
        let lo = |a: f32| (a / zn).min(a / zf);
        let hi = |a: f32| (a / zn).max(a / zf);
        let (cx, cy) = (0.5 * w as f32, 0.5 * h as f32);
        let (u0, u1) = (cx + f * lo(pc.x - r), cx + f * hi(pc.x + r));
        let (v0, v1) = (cy + f * lo(pc.y - r), cy + f * hi(pc.y + r));
        // Pixel i is covered when its centre i + 0.5 lies in [u0, u1].
        let first = |a: f32| (a - 0.5).ceil().max(0.0);
        let last = |a: f32, n: usize| (a - 0.5).floor().min(n as f32 - 1.0);
        let (i0, i1) = (first(u0), last(u1, w));
        let (j0, j1) = (first(v0), last(v1, h));
        if i0 > i1 || j0 > j1 {
            return None;
        }
        Some((i0 as usize, i1 as usize, j0 as usize, j1 as usize))
    }
}

impl Camera for CpuRenderer {
    fn model(&self) -> &CameraModel {
        &self.model
    }

    fn render(&mut self, scene: &Scene, pose: &CameraPose, frame: &mut Frame) -> Result<()> {
        let cfg = self.model.config;
        if frame.width != cfg.width || frame.height != cfg.height {
            return Err(Error::FrameSize {
                got_w: frame.width,
                got_h: frame.height,
                want_w: cfg.width,
                want_h: cfg.height,
            });
        }
        pose.validate()?;
        scene.validate()?;
        let l = &scene.light;
        let up = Vec3::from(l.direction).normalize_or_zero().z.max(0.0);
        self.ensure_shaded(l.ambient + l.intensity * up);
        match self.scratch.take() {
            None => self.render_internal(scene, pose, frame),
            Some(mut buf) => {
                self.render_internal(scene, pose, &mut buf);
                downsample(&buf, frame, cfg.supersample as usize);
                self.scratch = Some(buf);
            }
        }
        frame.update_target_stats();
        Ok(())
    }
}

/// Box-filters the supersampled buffer: mean colour, nearest depth, and the mask where the
/// target covers at least half of the samples.
fn downsample(src: &Frame, dst: &mut Frame, ss: usize) {
    let (w, h) = (dst.width as usize, dst.height as usize);
    let sw = src.width as usize;
    let n = (ss * ss) as u32;
    for y in 0..h {
        for x in 0..w {
            let mut acc = [0u32; 3];
            let mut cover = 0u32;
            let mut depth = f32::INFINITY;
            for sy in 0..ss {
                for sx in 0..ss {
                    let k = (y * ss + sy) * sw + x * ss + sx;
                    for (a, &c) in acc.iter_mut().zip(&src.rgb[3 * k..3 * k + 3]) {
                        *a += c as u32;
                    }
                    cover += src.mask[k] as u32;
                    depth = depth.min(src.depth[k]);
                }
            }
            let k = y * w + x;
            for (o, a) in dst.rgb[3 * k..3 * k + 3].iter_mut().zip(acc) {
                *o = ((a + n / 2) / n) as u8;
            }
            dst.mask[k] = (2 * cover >= n) as u8;
            dst.depth[k] = depth;
        }
    }
}
