//! One camera's image: per pixel, its samples (one ray, or a four-ray packet), shading,
//! vignetting, exposure, the response curve and sensor noise; the dashboard strip below.

use super::grid::PackedBox;
use super::noise::sensor_noise;
use super::packet::Packet;
use super::trace::{FrameDynamic, HitKind, SurfaceKey};
use super::Renderer;
use crate::sim::scene::{BoxPrim, Scene};
use crate::vision::GrayImage;
use nalgebra::Isometry3;

#[inline(always)]
fn rotate(r: &[[f32; 3]; 3], v: &[f32; 3]) -> [f32; 3] {
    [0, 1, 2].map(|i| r[i][0] * v[0] + r[i][1] * v[1] + r[i][2] * v[2])
}

impl Renderer {
    #[allow(clippy::too_many_arguments)]
    pub(super) fn render_camera(
        &self,
        scene: &Scene,
        camera: usize,
        world_from_camera: &Isometry3<f64>,
        frame_dynamic: &FrameDynamic,
        dynamic: &[BoxPrim],
        exposure: f32,
        noise_seed: u64,
    ) -> GrayImage {
        let rays = &self.cams[camera];
        let m = world_from_camera.rotation.to_rotation_matrix();
        let r_wc: [[f32; 3]; 3] = [0, 1, 2].map(|i| [0, 1, 2].map(|j| m[(i, j)] as f32));
        let r_cw: [[f32; 3]; 3] = [0, 1, 2].map(|i| [0, 1, 2].map(|j| m[(j, i)] as f32));
        let p = world_from_camera.translation.vector;
        let o_world = [p.x, p.y, p.z];
        let o = [
            (p.x - self.origin_xy[0]) as f32,
            (p.y - self.origin_xy[1]) as f32,
            p.z as f32,
        ];
        let lists = frame_dynamic.tile_lists(rays, &r_cw, &o);
        let (w, h) = (rays.width, rays.height);
        let dash = self.opts.dashboard_rows.min(h);
        let sigma = self.opts.noise_sigma.max(0.0);
        let exposure = exposure.max(0.0);
        let mut data = vec![0u8; w as usize * h as usize];
        let quantise = |g: f32, pixel: usize| {
            let n = if sigma > 0.0 {
                sigma * sensor_noise(noise_seed, camera as u64, pixel as u64)
            } else {
                0.0
            };
            (g + n + 0.5).clamp(0.0, 255.0) as u8
        };
        let dyn_boxes = &frame_dynamic.boxes;
        for y in 0..h - dash {
            for x in 0..w {
                let pixel = (y * w + x) as usize;
                let candidates = lists.get(rays.tile_of(x, y));
                let footprint = rays.footprint[pixel];
                let mut sum = 0.0f32;
                if rays.spp == 4 {
                    sum = self.pixel_packet(
                        scene, dynamic, dyn_boxes, candidates, &o, &o_world, &r_wc, pixel, camera,
                    );
                } else {
                    let dc = &rays.dirs[pixel];
                    if *dc != [0.0; 3] {
                        let d = rotate(&r_wc, dc);
                        let (t, kind, inv) = self.nearest(&o, &d, dyn_boxes, candidates);
                        let key = self.surface_of(&o, &d, &inv, (t, kind), dyn_boxes);
                        let p = [0, 1, 2].map(|i| o_world[i] + f64::from(t) * f64::from(d[i]));
                        sum = self.shade(scene, dynamic, key, &p, t, &d, footprint);
                    }
                }
                data[pixel] = quantise(self.lut.grey(sum * rays.gain[pixel] * exposure), pixel);
            }
        }
        let strip = &self.dashboards[camera];
        for y in h - dash..h {
            for x in 0..w {
                let pixel = (y * w + x) as usize;
                let g = strip
                    .get(((y - (h - dash)) * w + x) as usize)
                    .copied()
                    .unwrap_or(0.0);
                data[pixel] = quantise(g, pixel);
            }
        }
        GrayImage {
            width: w,
            height: h,
            data,
        }
    }

    /// The four samples of `pixel` as one packet: visibility per sample, shading once per
    /// surface they land on (at the mean of those samples' hit points, filtered over the whole
    /// pixel's footprint), weighted by the number of samples on it, as in multisample
    /// anti-aliasing. Returns the sum over samples.
    #[allow(clippy::too_many_arguments)]
    #[inline]
    fn pixel_packet(
        &self,
        scene: &Scene,
        dynamic: &[BoxPrim],
        dyn_boxes: &[PackedBox],
        candidates: &[u32],
        o: &[f32; 3],
        o_world: &[f64; 3],
        r_wc: &[[f32; 3]; 3],
        pixel: usize,
        camera: usize,
    ) -> f32 {
        let rays = &self.cams[camera];
        let mut packet = Packet {
            o: *o,
            d: [[0.0; 3]; 4],
            inv: [[0.0; 3]; 4],
            centre: rotate(r_wc, &rays.packet_centre[pixel]),
            theta: rays.packet_theta[pixel],
        };
        let mut near = [(0.0f32, HitKind::Sky); 4];
        let mut valid = [false; 4];
        for l in 0..4 {
            let dc = &rays.dirs[pixel * 4 + l];
            valid[l] = *dc != [0.0; 3];
            packet.d[l] = if valid[l] {
                rotate(r_wc, dc)
            } else {
                packet.centre
            };
        }
        // Reciprocals four lanes at a time (as `inverse_direction`).
        let mut comp = [[0.0f32; 4]; 3];
        for (a, c) in comp.iter_mut().enumerate() {
            for l in 0..4 {
                let v = packet.d[l][a];
                c[l] = 1.0
                    / if v.abs() < 1e-20 {
                        1e-20f32.copysign(v)
                    } else {
                        v
                    };
            }
        }
        for l in 0..4 {
            packet.inv[l] = [comp[0][l], comp[1][l], comp[2][l]];
            if valid[l] {
                near[l] = self.near_hit(o, &packet.d[l], &packet.inv[l], dyn_boxes, candidates);
            }
        }
        let boxes = self.grid.cast4(&packet, near.map(|(t, _)| t));
        let mut keys = [SurfaceKey::Sky; 4];
        let mut ts = [0.0f32; 4];
        for l in 0..4 {
            let hit = match boxes[l] {
                Some((t, b)) => (t, HitKind::Static(b)),
                None => near[l],
            };
            keys[l] = self.surface_of(o, &packet.d[l], &packet.inv[l], hit, dyn_boxes);
            ts[l] = hit.0;
        }
        let footprint = 2.0 * rays.footprint[pixel];
        let mut sum = 0.0;
        let mut done = [false; 4];
        for l in 0..4 {
            if !valid[l] || done[l] {
                continue;
            }
            if keys[l] == SurfaceKey::Sky {
                sum += scene.sky_radiance;
                continue;
            }
            let (mut n, mut t_sum, mut p) = (0.0f32, 0.0f32, [0.0f64; 3]);
            for k in l..4 {
                if valid[k] && !done[k] && keys[k] == keys[l] {
                    done[k] = true;
                    n += 1.0;
                    t_sum += ts[k];
                    let d = &packet.d[k];
                    (0..3).for_each(|i| p[i] += o_world[i] + f64::from(ts[k]) * f64::from(d[i]));
                }
            }
            let p = p.map(|v| v / f64::from(n));
            let t = t_sum / n;
            sum += n * self.shade(scene, dynamic, keys[l], &p, t, &packet.d[l], footprint);
        }
        sum
    }
}
