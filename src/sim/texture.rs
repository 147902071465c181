//! Texture synthesis for the simulator: the real photos (`brick.png`, `grass.png`,
//! `gravel.png`, loaded at the edge and passed in) made tileable and mixed with procedural
//! detail, with a deterministic procedural stand-in for each photo when it is missing.
//!
//! Texture coordinates (see [`crate::sim::render`]): on vertical faces columns run along the
//! face as seen from outside and rows run down (`t = (−z + offset_v) / mpt`), so with
//! `offset_m[1] = 0` a texture's bottom row sits at `z = 0`; on the ground and on box tops
//! columns run east and rows south.
//!
//! Sizes: 32² to ~720 × 1080 grey texels; a [`TextureLibrary`] holds about 30 (≈ 10 MB).

pub mod canvas;
pub mod facade;
pub mod noise;
pub mod photo;
pub mod surfaces;
mod window;

pub use canvas::Canvas;
pub use facade::{facade, FacadeStyle, WallKind};
pub use noise::Rng;
pub use photo::{
    brick_fallback, grass_fallback, gravel_fallback, make_tileable, BRICK_PHOTO_METRES_PER_TEXEL,
    GRASS_PHOTO_METRES_PER_TEXEL, GRAVEL_PHOTO_METRES_PER_TEXEL,
};
pub use surfaces::{
    asphalt, bark, car_end, car_side, foliage, post, sidewalk, sign_panel, sky, tunnel_ceiling,
    tunnel_lamp, tunnel_wall,
};

use crate::sim::scene::{Texture, TextureId};
use crate::vision::GrayImage;

/// A grey image as a texture of `metres_per_texel`.
pub fn texture_from_gray(img: &GrayImage, metres_per_texel: f64) -> Texture {
    Texture {
        width: img.width,
        height: img.height,
        data: img.data.clone(),
        metres_per_texel,
    }
}

fn usable(t: Option<&Texture>) -> Option<&Texture> {
    t.filter(|t| {
        t.width >= 8 && t.height >= 8 && t.data.len() == t.width as usize * t.height as usize
    })
}

/// The three photo textures, tileable.
#[derive(Debug, Clone, PartialEq)]
pub struct Photos {
    pub brick: Texture,
    pub grass: Texture,
    pub gravel: Texture,
    /// Which of brick, grass, gravel came from a real photo.
    pub real: [bool; 3],
}

impl Photos {
    /// Given photos made tileable ([`make_tileable`], 15 % blend); missing ones procedural.
    pub fn or_procedural(
        brick: Option<&Texture>,
        grass: Option<&Texture>,
        gravel: Option<&Texture>,
        seed: u64,
    ) -> Self {
        let (b, g, v) = (usable(brick), usable(grass), usable(gravel));
        Self {
            brick: b.map_or_else(|| brick_fallback(seed), |t| make_tileable(t, 0.15)),
            grass: g.map_or_else(|| grass_fallback(seed ^ 1), |t| make_tileable(t, 0.15)),
            gravel: v.map_or_else(|| gravel_fallback(seed ^ 2), |t| make_tileable(t, 0.15)),
            real: [b.is_some(), g.is_some(), v.is_some()],
        }
    }

    /// All three procedural.
    pub fn procedural(seed: u64) -> Self {
        Self::or_procedural(None, None, None, seed)
    }
}

/// A set of textures for a city, with the id of each kind in `textures`.
#[derive(Debug, Clone, PartialEq)]
pub struct TextureLibrary {
    pub textures: Vec<Texture>,
    pub facades: Vec<TextureId>,
    pub asphalt: TextureId,
    pub sidewalk: TextureId,
    /// The grass photo itself (verges, parks).
    pub grass: TextureId,
    /// The gravel photo itself.
    pub gravel: TextureId,
    pub tunnel_wall: TextureId,
    pub tunnel_ceiling: TextureId,
    pub tunnel_lamp: TextureId,
    pub car_sides: Vec<TextureId>,
    pub car_ends: Vec<TextureId>,
    pub foliage: TextureId,
    pub bark: TextureId,
    pub post: TextureId,
    pub signs: Vec<TextureId>,
    pub sky: TextureId,
}

impl TextureLibrary {
    /// `facades` facade styles, `cars` car paint tones and 4 sign panels, deterministic from `seed`.
    pub fn build(photos: &Photos, facades: usize, cars: usize, seed: u64) -> Self {
        let mut textures = Vec::new();
        let mut add = |t: Texture| {
            textures.push(t);
            (textures.len() - 1) as TextureId
        };
        let mut rng = Rng::new(seed);
        let facade_ids = (0..facades.max(1))
            .map(|i| {
                let style = FacadeStyle::random(&mut rng);
                add(facade(
                    &photos.brick,
                    &style,
                    noise::hash3(seed, 1, i as u64),
                ))
            })
            .collect();
        let asphalt = add(asphalt(&photos.gravel, noise::hash3(seed, 2, 0)));
        let sidewalk = add(sidewalk(&photos.gravel, noise::hash3(seed, 3, 0)));
        let grass = add(photos.grass.clone());
        let gravel = add(photos.gravel.clone());
        let tunnel_wall = add(tunnel_wall(noise::hash3(seed, 4, 0)));
        let tunnel_ceiling = add(tunnel_ceiling(noise::hash3(seed, 5, 0)));
        let tunnel_lamp = add(tunnel_lamp(noise::hash3(seed, 6, 0)));
        let (mut car_sides, mut car_ends) = (Vec::new(), Vec::new());
        for i in 0..cars.max(1) {
            let tone = rng.range(40.0, 230.0);
            car_sides.push(add(car_side(noise::hash3(seed, 7, i as u64), tone)));
            car_ends.push(add(car_end(noise::hash3(seed, 8, i as u64), tone)));
        }
        let foliage = add(foliage(&photos.grass, noise::hash3(seed, 9, 0)));
        let bark = add(bark(noise::hash3(seed, 10, 0)));
        let post = add(post(noise::hash3(seed, 11, 0)));
        let signs = (0..4)
            .map(|i| add(sign_panel(noise::hash3(seed, 12, i))))
            .collect();
        let sky = add(sky(noise::hash3(seed, 13, 0)));
        Self {
            textures,
            facades: facade_ids,
            asphalt,
            sidewalk,
            grass,
            gravel,
            tunnel_wall,
            tunnel_ceiling,
            tunnel_lamp,
            car_sides,
            car_ends,
            foliage,
            bark,
            post,
            signs,
            sky,
        }
    }
}

#[cfg(test)]
mod tests;
