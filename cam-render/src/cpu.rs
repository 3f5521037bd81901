//! [`CpuRenderer`]: a per-pixel ray caster with screen-space culling, for small images.

use glam::Vec3;

use crate::Camera;
use crate::camera::{CameraConfig, CameraModel, CameraPose};
use crate::error::{Error, Result};
use crate::frame::Frame;
use crate::scene::{GroundTexture, Primitive, Scene};
use crate::texture::Texture;

/// An inclusive pixel rectangle `(i0, i1, j0, j1)`.
type Rect = (usize, usize, usize, usize);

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

    /// Renders into `buf` at the internal resolution; returns the union of the target
    /// primitives' screen rectangles (where the mask can be non-zero) and the number of
    /// internal pixels the target covers with every other primitive removed.
    fn render_internal(
        &self,
        scene: &Scene,
        pose: &CameraPose,
        buf: &mut Frame,
    ) -> (Option<Rect>, u32) {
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
            debug_assert!(tex.len() == n * n);
            let scale = n as f32 / self.texture.period;
            let wrap = n as u32 - 1;
            let shift = n.trailing_zeros();
            let rgb = &mut buf.rgb[3 * j * w..3 * (j + 1) * w];
            let depth = &mut buf.depth[j * w..(j + 1) * w];
            buf.mask[j * w..(j + 1) * w].fill(0);
            // Chunks of 64 pixels: a branch-free pass computes every pixel's ground depth and
            // texel index (it vectorises), then a second pass gathers and stores.
            const CHUNK: usize = 64;
            let ground_visible = o.z > 0.0;
            let mut t_buf = [0.0f32; CHUNK];
            let mut idx = [0u32; CHUNK];
            for (c, cols) in self.col[..w].chunks(CHUNK).enumerate() {
                // Count of pixels of the chunk that are not ground (branch-free, vectorises).
                let mut not_ground = 0u32;
                for ((&cx, t_out), i_out) in cols.iter().zip(t_buf.iter_mut()).zip(idx.iter_mut()) {
                    let dx = base.x + r0.x * cx;
                    let dy = base.y + r0.y * cx;
                    let dz = base.z + r0.z * cx;
                    let t = -o.z / dz;
                    let ti = wrapped_floor((o.x + t * dx) * scale) & wrap;
                    let tj = wrapped_floor((o.y + t * dy) * scale) & wrap;
                    *t_out = t;
                    *i_out = (tj << shift) | ti;
                    not_ground += u32::from(!(t > 0.0 && t < far));
                }
                let px0 = c * CHUNK;
                let m = cols.len();
                let rgb_c = &mut rgb[3 * px0..3 * (px0 + m)];
                let dep_c = &mut depth[px0..px0 + m];
                if ground_visible && not_ground == 0 {
                    // The common case: a tight gather. Each texel is stored as four bytes whose
                    // last one the next pixel overwrites; the chunk's last pixel stores three.
                    dep_c.copy_from_slice(&t_buf[..m]);
                    for (q, &i) in idx[..m - 1].iter().enumerate() {
                        rgb_c[3 * q..3 * q + 4].copy_from_slice(&tex[i as usize]);
                    }
                    let q = m - 1;
                    rgb_c[3 * q..3 * q + 3].copy_from_slice(&tex[idx[q] as usize][..3]);
                    continue;
                }
                for (q, ((px, dep), &cx)) in rgb_c
                    .chunks_exact_mut(3)
                    .zip(dep_c.iter_mut())
                    .zip(cols)
                    .enumerate()
                {
                    let t = t_buf[q];
                    if ground_visible && t > 0.0 && t < far {
                        px.copy_from_slice(&tex[idx[q] as usize][..3]);
                        *dep = t;
                    } else {
                        let d = base + r0 * cx;
                        let e = (d.z / d.length()).clamp(0.0, 1.0);
                        let sky = [0, 1, 2].map(|k| (sky_h[k] + (sky_z[k] - sky_h[k]) * e) as u8);
                        px.copy_from_slice(&sky);
                        *dep = far;
                    }
                }
            }
        }
        // Primitives, each over its projected bounding box: the target's first, so that the
        // mask then counts its unoccluded pixels; the nearest surface wins in either order.
        let (amb, dif) = (scene.light.ambient, scene.light.intensity);
        let mut target_rect: Option<Rect> = None;
        let mut unoccluded = 0;
        let targets = scene.primitives.iter().filter(|p| p.target);
        let others = scene.primitives.iter().filter(|p| !p.target);
        let mut others_started = false;
        for p in targets.chain(others) {
            if !p.target && !others_started {
                others_started = true;
                unoccluded = count_mask(buf, target_rect);
            }
            let Some((i0, i1, j0, j1)) = self.screen_rect(p, pose, f_int) else {
                continue;
            };
            if p.target {
                target_rect = Some(match target_rect {
                    None => (i0, i1, j0, j1),
                    Some((a, b, c, d)) => (a.min(i0), b.max(i1), c.min(j0), d.max(j1)),
                });
            }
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
        if !others_started {
            unoccluded = count_mask(buf, target_rect);
        }
        (target_rect, unoccluded)
    }

    /// The inclusive pixel rectangle `(i0, i1, j0, j1)` that can show `p`, or `None`: the
    /// projection of the corners of its world bounding box (the whole image when a corner
    /// is behind the near plane).
    fn screen_rect(&self, p: &Primitive, pose: &CameraPose, f: f32) -> Option<Rect> {
        let (lo, hi) = p.shape.aabb();
        let rt = pose.rotation.transpose();
        let near = self.model.config.near;
        let (w, h) = (self.iw as usize, self.ih as usize);
        let (mut u0, mut u1, mut v0, mut v1) = (
            f32::INFINITY,
            f32::NEG_INFINITY,
            f32::INFINITY,
            f32::NEG_INFINITY,
        );
        let mut behind = 0;
        for k in 0..8 {
            let corner = Vec3::new(
                if k & 1 == 0 { lo.x } else { hi.x },
                if k & 2 == 0 { lo.y } else { hi.y },
                if k & 4 == 0 { lo.z } else { hi.z },
            );
            let c = rt * (corner - pose.position);
            if c.z < near {
                behind += 1;
                continue;
            }
            let (u, v) = (c.x / c.z, c.y / c.z);
            u0 = u0.min(u);
            u1 = u1.max(u);
            v0 = v0.min(v);
            v1 = v1.max(v);
        }
        if behind == 8 {
            return None;
        }
        if behind > 0 {
            return Some((0, w - 1, 0, h - 1));
        }
        let (cx, cy) = (0.5 * w as f32, 0.5 * h as f32);
        // Pixel i is covered when its centre i + 0.5 lies in [u0, u1].
        let first = |a: f32| (a - 0.5).ceil().max(0.0);
        let last = |a: f32, n: usize| (a - 0.5).floor().min(n as f32 - 1.0);
        let (i0, i1) = (first(cx + f * u0), last(cx + f * u1, w));
        let (j0, j1) = (first(cy + f * v0), last(cy + f * v1, h));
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

    fn set_ground(&mut self, ground: GroundTexture) -> Result<()> {
        CpuRenderer::set_ground(self, ground);
        Ok(())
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
            None => {
                let (rect, unoccluded) = self.render_internal(scene, pose, frame);
                frame.update_target_stats_in(rect);
                frame.unoccluded_pixels = unoccluded;
            }
            Some(mut buf) => {
                let (_, unoccluded) = self.render_internal(scene, pose, &mut buf);
                downsample(&buf, frame, cfg.supersample as usize);
                self.scratch = Some(buf);
                frame.update_target_stats();
                let n = cfg.supersample * cfg.supersample;
                frame.unoccluded_pixels = (unoccluded + n / 2) / n;
            }
        }
        Ok(())
    }
}

/// The mask's pixel count over the inclusive rectangle (zero without one).
fn count_mask(buf: &Frame, rect: Option<Rect>) -> u32 {
    let Some((i0, i1, j0, j1)) = rect else {
        return 0;
    };
    let w = buf.width as usize;
    (j0..=j1)
        .map(|j| {
            buf.mask[j * w + i0..=j * w + i1]
                .iter()
                .map(|&m| m as u32)
                .sum::<u32>()
        })
        .sum()
}

/// The number of pixels of a `model` frame from `pose` that show `scene`'s target when every
/// other primitive is removed (a target-only ray cast: a fallback for backends that draw
/// everything in one pass).
#[cfg_attr(not(any(feature = "wgpu", test)), allow(dead_code))]
pub(crate) fn unoccluded_target_pixels(
    model: &CameraModel,
    scene: &Scene,
    pose: &CameraPose,
) -> u32 {
    let cfg = &model.config;
    let (w, h) = (cfg.width as usize, cfg.height as usize);
    let f = model.focal;
    let r = pose.rotation;
    let mut n = 0;
    let targets: Vec<_> = scene
        .primitives
        .iter()
        .filter(|p| p.target)
        .map(|p| p.shape.prepare(pose.position))
        .collect();
    if targets.is_empty() {
        return 0;
    }
    for j in 0..h {
        let y = (j as f32 + 0.5 - 0.5 * h as f32) / f;
        for i in 0..w {
            let x = (i as f32 + 0.5 - 0.5 * w as f32) / f;
            let d = r.x_axis * x + r.y_axis * y + r.z_axis;
            let ground = if d.z < 0.0 && pose.position.z > 0.0 {
                -pose.position.z / d.z
            } else {
                cfg.far
            };
            let far = ground.min(cfg.far);
            if targets
                .iter()
                .any(|t| t.intersect(d, cfg.near, far).is_some())
            {
                n += 1;
            }
        }
    }
    n
}

/// `floor(v)` modulo 2^22 as the low bits of an integer, for |v| < 2^22: adding 1.5 * 2^23
/// leaves the integer part of `v - 0.5` in the mantissa (round to nearest), which float
/// arithmetic does in vector registers where a float-to-int conversion would not.
#[inline(always)]
fn wrapped_floor(v: f32) -> u32 {
    const MAGIC: f32 = 12_582_912.0;
    (v - 0.5 + MAGIC).to_bits()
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

#[cfg(test)]
mod tests {
    use super::*;
    use crate::camera::CameraConfig;
    use glam::Quat;

    #[test]
    fn the_fallback_count_matches_the_two_pass_count() {
        let mut cam = CpuRenderer::new(CameraConfig::default(), GroundTexture::default()).unwrap();
        let mut scene = Scene::default();
        scene.add_post(1.5, 0.05, 2.0, [200, 200, 200]);
        scene.set_target([Primitive {
            shape: crate::scene::Shape::Capsule {
                a: Vec3::new(3.0, 0.0, 0.3),
                b: Vec3::new(3.0, 0.0, 1.5),
                radius: 0.25,
            },
            color: [200, 30, 30],
            target: true,
        }]);
        let pose = cam.model().pose(Vec3::new(0.0, 0.0, 2.0), Quat::IDENTITY);
        let mut f = cam.new_frame();
        cam.render(&scene, &pose, &mut f).unwrap();
        assert!(f.target_pixels < f.unoccluded_pixels);
        assert_eq!(
            unoccluded_target_pixels(cam.model(), &scene, &pose),
            f.unoccluded_pixels
        );
    }
}
