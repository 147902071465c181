//! A scenario's world, ready to render any frame: the city, the route, the traffic, the lit
//! scenes (one per lap's lighting) and the renderer. `navgate sim` renders it into a dataset;
//! the daemon's `sim` camera renders it live.

use crate::camera::StereoRig;
use crate::sim::city::City;
use crate::sim::lighting::Sun;
use crate::sim::render::{metered_mean, next_exposure, RenderOptions, Renderer};
use crate::sim::route::Route;
use crate::sim::scenario::Scenario;
use crate::sim::scene::Scene;
use crate::sim::texture::{Photos, TextureLibrary};
use crate::sim::traffic::Traffic;
use crate::vision::GrayImage;

/// Auto-exposure: target mean grey and the loop's rate.
pub const EXPOSURE_TARGET: f32 = 110.0;
pub const EXPOSURE_RATE: f32 = 0.6;
/// Warm-up iterations of the exposure on frame 0 before the drive starts.
const EXPOSURE_WARMUP: usize = 6;
/// Facade and car texture variants in the library.
const FACADE_STYLES: usize = 12;
const CAR_TONES: usize = 6;

/// Everything a frame's rendering reads.
pub struct SimWorld {
    pub route: Route,
    pub city: City,
    traffic: Traffic,
    lib: TextureLibrary,
    suns: Vec<Sun>,
    scenes: Vec<Scene>,
    renderer: Renderer,
    /// Camera frame rate of the scenario.
    pub fps: f64,
    /// The drive's seed (sensor noise).
    seed: u64,
}

impl SimWorld {
    /// The world of `sc` seen by `rig`; `photos` texture the city (procedural stand-ins when
    /// missing); the dashboard rows follow from the scenario.
    pub fn new(sc: &Scenario, rig: &StereoRig, photos: &Photos, render: RenderOptions) -> Self {
        let city = City::new(sc);
        let route = Route::new(sc, &city.grid);
        let traffic = Traffic::new(sc, &city);
        let render_opts = RenderOptions {
            dashboard_rows: Self::dashboard_rows(sc, rig),
            ..render
        };
        let lib = TextureLibrary::build(photos, FACADE_STYLES, CAR_TONES, sc.scenario.seed);
        let laps_lit = (sc.route.laps as usize).min(sc.lighting.len()).max(1);
        let o = sc.origin;
        let suns: Vec<Sun> = (0..laps_lit)
            .map(|k| Sun::new(&sc.lighting_for_lap(k), o.lat_deg, sc.scenario.utc_start))
            .collect();
        let scenes: Vec<Scene> = suns.iter().map(|s| city.scene(&lib, s)).collect();
        let renderer = Renderer::new(&scenes[0], rig, render_opts);
        Self {
            route,
            city,
            traffic,
            lib,
            suns,
            scenes,
            renderer,
            fps: sc.camera.fps,
            seed: sc.scenario.drive_seed(),
        }
    }

    /// Bottom rows showing the dashboard (the scenario's fraction of the image height).
    pub fn dashboard_rows(sc: &Scenario, rig: &StereoRig) -> u32 {
        (sc.camera.dashboard_fraction * f64::from(rig.left.height)).round() as u32
    }

    pub fn render_options(&self) -> &RenderOptions {
        self.renderer.options()
    }

    /// The stereo pair of frame `k` (at `t = k / fps`) at `exposure`.
    pub fn render(&self, k: usize, exposure: f32) -> (GrayImage, GrayImage) {
        let t = k as f64 / self.fps;
        let lap = (self.route.state(t).lap as usize).min(self.scenes.len() - 1);
        let dynamic = self
            .traffic
            .boxes_at(t, &self.city, &self.lib, &self.suns[lap]);
        let pose = self.route.world_from_left_camera(t);
        let noise_seed = self.seed ^ (k as u64).wrapping_mul(0x9E37_79B9_7F4A_7C15);
        self.renderer
            .render(&self.scenes[lap], &pose, &dynamic, exposure, noise_seed)
    }

    /// The exposure of the next frame after `left` was taken at `exposure`.
    pub fn next_exposure(&self, exposure: f32, left: &GrayImage) -> f32 {
        next_exposure(
            exposure,
            metered_mean(left, self.renderer.options().dashboard_rows),
            EXPOSURE_TARGET,
            EXPOSURE_RATE,
        )
    }

    /// The exposure of frame `k` after the warm-up on it.
    pub fn warm_up_exposure_at(&self, k: usize) -> f32 {
        let mut e = 1.0;
        for _ in 0..EXPOSURE_WARMUP {
            let (left, _) = self.render(k, e);
            e = next_exposure(
                e,
                metered_mean(&left, self.renderer.options().dashboard_rows),
                EXPOSURE_TARGET,
                1.0,
            );
        }
        e
    }
}
