//! One camera's image: per pixel, its samples (one ray, or a four-ray packet), shading,
//! vignetting, exposure, the response curve and sensor noise; the dashboard strip below.

use super::grid::PackedBox;
use super::noise::{noise_at, noise_key};
use super::packet::Packet;
use super::trace::{FrameDynamic, HitKind, SurfaceKey};
use super::Renderer;
use crate::sim::scene::{BoxPrim, Scene};
use crate::vision::GrayImage;
use nalgebra::Isometry3;

#[inline(always)]
fn rotate(r: &[[f32; 3]; 3], v: &[f32; 3]) -> [f32; 3] {
    let row = |i: usize| r[i][0] * v[0] + r[i][1] * v[1] + r[i][2] * v[2];
    [row(0), row(1), row(2)]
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
        let noise_key = noise_key(noise_seed, camera as u64);
        let quantise = |g: f32, pixel: usize| {
            let n = if sigma > 0.0 {
                sigma * noise_at(noise_key, pixel as u64)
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
                        let at = |i: usize| o_world[i] + f64::from(t) * f64::from(d[i]);
                        let p = [at(0), at(1), at(2)];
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
    // Four-lane packets index several per-lane arrays with one lane index.
    #[allow(clippy::needless_range_loop)]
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
        // Common case: all four samples on one surface.
        if valid == [true; 4] && keys[1] == keys[0] && keys[2] == keys[0] && keys[3] == keys[0] {
            if keys[0] == SurfaceKey::Sky {
                return 4.0 * scene.sky_radiance;
            }
            let q = |i: usize| {
                let d = &packet.d;
                ts[0] * d[0][i] + ts[1] * d[1][i] + ts[2] * d[2][i] + ts[3] * d[3][i]
            };
            let p = [
                o_world[0] + f64::from(0.25 * q(0)),
                o_world[1] + f64::from(0.25 * q(1)),
                o_world[2] + f64::from(0.25 * q(2)),
            ];
            let t = 0.25 * (ts[0] + ts[1] + ts[2] + ts[3]);
            return 4.0 * self.shade(scene, dynamic, keys[0], &p, t, &packet.d[0], footprint);
        }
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
            // Mean hit offset from the camera (f32 is ample over a pixel), then world f64.
            let (mut n, mut t_sum, mut q) = (0usize, 0.0f32, [0.0f32; 3]);
            for k in l..4 {
                if valid[k] && !done[k] && keys[k] == keys[l] {
                    done[k] = true;
                    n += 1;
                    t_sum += ts[k];
                    let d = &packet.d[k];
                    q = [
                        q[0] + ts[k] * d[0],
                        q[1] + ts[k] * d[1],
                        q[2] + ts[k] * d[2],
                    ];
                }
            }
            let inv_n = [1.0, 1.0, 0.5, 1.0 / 3.0, 0.25][n];
            let p = [
                o_world[0] + f64::from(q[0] * inv_n),
                o_world[1] + f64::from(q[1] * inv_n),
                o_world[2] + f64::from(q[2] * inv_n),
            ];
            let shaded = self.shade(
                scene,
                dynamic,
                keys[l],
                &p,
                t_sum * inv_n,
                &packet.d[l],
                footprint,
            );
            sum += n as f32 * shaded;
        }
        sum
    }
}
