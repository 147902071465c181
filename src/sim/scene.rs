//! A renderable scene: textured axis-aligned boxes and ground patches under a sky.
//!
//! Everything the city builder makes (facades, tunnel walls and ceilings, lamps, trees, posts,
//! parked and moving vehicles, roads, sidewalks) is one of these primitives, so the renderer
//! knows nothing of cities.

/// A grey albedo texture, tiled over surfaces at `metres_per_texel`.
#[derive(Debug, Clone, PartialEq)]
pub struct Texture {
    pub width: u32,
    pub height: u32,
    /// Row-major albedo, 0-255.
    pub data: Vec<u8>,
    pub metres_per_texel: f64,
}

/// Index into [`Scene::textures`].
pub type TextureId = u32;

/// Appearance of one face.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Material {
    pub texture: TextureId,
    /// Multiplies the texture's albedo.
    pub albedo: f32,
    /// Light the surface gives off by itself (tunnel lamps, lit windows), in the same units as
    /// illumination; added after lighting.
    pub emissive: f32,
    /// Texture offset, metres, so neighbouring boxes do not repeat the same texels.
    pub offset_m: [f64; 2],
}

/// Face order of [`BoxPrim::faces`]: −x, +x, −y, +y, −z, +z.
pub const FACE_NAMES: [&str; 6] = ["-x", "+x", "-y", "+y", "-z", "+z"];

/// An axis-aligned box in the world frame, metres, with per-face material and illumination.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct BoxPrim {
    pub min: [f64; 3],
    pub max: [f64; 3],
    pub faces: [Material; 6],
    /// Illumination reaching each face (sun + sky for outdoor faces, lamps inside tunnels).
    pub illumination: [f32; 6],
}

/// A textured rectangle of the ground plane `z = 0` (road, sidewalk, markings, tunnel floor).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct GroundPatch {
    pub min: [f64; 2],
    pub max: [f64; 2],
    pub material: Material,
    pub illumination: f32,
    /// Higher wins where patches overlap (markings over road over sidewalk).
    pub layer: u8,
}

/// Everything static in the world.
#[derive(Debug, Clone, PartialEq)]
pub struct Scene {
    pub textures: Vec<Texture>,
    pub boxes: Vec<BoxPrim>,
    pub ground: Vec<GroundPatch>,
    /// Ground outside every patch.
    pub default_ground: Material,
    pub default_ground_illumination: f32,
    /// Radiance of the sky (rays that hit nothing).
    pub sky_radiance: f32,
}
