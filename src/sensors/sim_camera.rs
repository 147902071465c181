//! The simulator as a live camera: each call renders the scenario's frame of the moment
//! (`k = ⌊dataset time now · fps⌋`, never one already given), so a renderer slower than the
//! scenario's frame rate gives fewer frames, as a real camera's slow consumer would see; the
//! exposure chain runs over the frames rendered.

use super::camera::Pacing;
use super::dataset::DatasetError;
use super::{FrameSource, StereoFrame};
use crate::camera::StereoRig;
use crate::sim::world::SimWorld;
use crate::time::Timestamp;
use std::sync::Arc;

/// A live-rendered [`SimWorld`].
pub struct SimCamera {
    world: Arc<SimWorld>,
    rig: StereoRig,
    pacing: Pacing,
    next_k: usize,
    /// Frames of the drive (the route's end or the scenario's duration).
    frames: usize,
    exposure: Option<f32>,
}

impl SimCamera {
    /// `seconds`: the drive's length in dataset time.
    pub fn new(world: Arc<SimWorld>, rig: StereoRig, pacing: Pacing, seconds: f64) -> Self {
        let frames = (seconds * world.fps + 1e-9).floor().max(0.0) as usize;
        Self {
            world,
            rig,
            pacing,
            next_k: 0,
            frames,
            exposure: None,
        }
    }
}

impl FrameSource for SimCamera {
    fn next_frame(&mut self) -> Option<Result<StereoFrame, DatasetError>> {
        let fps = self.world.fps;
        let now_s = self.pacing.dataset_s(Timestamp::now());
        let k = self.next_k.max((now_s * fps).floor().max(0.0) as usize);
        if k >= self.frames {
            return None;
        }
        let exposure = match self.exposure {
            Some(e) => e,
            None => self.world.warm_up_exposure_at(k),
        };
        let (left, right) = self.world.render(k, exposure);
        self.exposure = Some(self.world.next_exposure(exposure, &left));
        self.next_k = k + 1;
        Some(Ok(StereoFrame {
            index: k as u64,
            t: Timestamp::from_secs_f64(k as f64 / fps),
            left,
            right,
        }))
    }

    fn rig(&self) -> &StereoRig {
        &self.rig
    }

    fn dashboard_rows(&self) -> u32 {
        self.world.render_options().dashboard_rows
    }
}
