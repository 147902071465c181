//! Deterministic hashing, a small PRNG and tileable fractal value noise for procedural textures.

/// SplitMix64 finaliser: a bijective 64-bit mix (Steele, Lea, Flood 2014).
pub fn mix64(mut z: u64) -> u64 {
    z = z.wrapping_add(0x9E37_79B9_7F4A_7C15);
    z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
    z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
    z ^ (z >> 31)
}

/// Hash of a seed and two integers.
pub fn hash3(seed: u64, a: u64, b: u64) -> u64 {
    mix64(seed ^ mix64(a.wrapping_mul(0xD6E8_FEB8_6659_FD93) ^ mix64(b)))
}

/// The top 24 bits of `h` as a uniform value in `[0, 1)`.
pub fn unit_from_hash(h: u64) -> f32 {
    (h >> 40) as f32 * (1.0 / 16_777_216.0)
}

/// SplitMix64 generator: deterministic from its seed.
#[derive(Debug, Clone)]
pub struct Rng {
    state: u64,
}

impl Rng {
    /// A generator seeded with `seed`.
    pub fn new(seed: u64) -> Self {
        Self { state: mix64(seed) }
    }

    /// Next 64 random bits.
    pub fn next_u64(&mut self) -> u64 {
        self.state = self.state.wrapping_add(0x9E37_79B9_7F4A_7C15);
        mix64(self.state)
    }

    /// Uniform in `[0, 1)`.
    pub fn unit(&mut self) -> f32 {
        unit_from_hash(self.next_u64())
    }

    /// Uniform in `[lo, hi)`.
    pub fn range(&mut self, lo: f32, hi: f32) -> f32 {
        lo + (hi - lo) * self.unit()
    }

    /// Uniform integer in `[0, n)`; 0 when `n = 0`.
    pub fn below(&mut self, n: u32) -> u32 {
        (((self.next_u64() >> 32) * u64::from(n)) >> 32) as u32
    }

    /// `true` with probability `p`.
    pub fn chance(&mut self, p: f32) -> bool {
        self.unit() < p
    }
}

/// `⌊x⌋` for `|x| < 2⁶³` without a libm call.
#[inline(always)]
pub fn floor_i64(x: f64) -> i64 {
    let i = x as i64;
    i - i64::from((i as f64) > x)
}

/// `v mod n` in `[0, n)`, skipping the division when `v` is already in range.
#[inline(always)]
pub fn wrap(v: i64, n: i64) -> i64 {
    if (0..n).contains(&v) {
        v
    } else {
        v.rem_euclid(n)
    }
}

/// Value noise with periods `period_x`, `period_y` lattice cells: hashed lattice values in
/// `[0, 1)`, smoothstep-interpolated (`3f² − 2f³`). `(x, y)` in lattice units.
pub fn value_noise(x: f32, y: f32, period_x: u32, period_y: u32, seed: u64) -> f32 {
    let (fx, fy) = (floor_i64(f64::from(x)), floor_i64(f64::from(y)));
    let (tx, ty) = (x - fx as f32, y - fy as f32);
    let (px, py) = (i64::from(period_x.max(1)), i64::from(period_y.max(1)));
    let ix = wrap(fx, px);
    let iy = wrap(fy, py);
    let ix1 = wrap(ix + 1, px);
    let iy1 = wrap(iy + 1, py);
    let v = |a: i64, b: i64| unit_from_hash(hash3(seed, a as u64, b as u64));
    let sx = tx * tx * (3.0 - 2.0 * tx);
    let sy = ty * ty * (3.0 - 2.0 * ty);
    let top = v(ix, iy) + (v(ix1, iy) - v(ix, iy)) * sx;
    let bottom = v(ix, iy1) + (v(ix1, iy1) - v(ix, iy1)) * sx;
    top + (bottom - top) * sy
}

/// Tileable fractal noise over a `width × height` texel grid: `Σ_o gain^o · noise(2^o · cells)`
/// for `octaves` octaves, the first with `cells` lattice cells across the width (the height gets
/// `cells · height / width`, rounded, so both axes tile), rescaled to `[0, 1]`.
pub fn fractal_noise(
    width: u32,
    height: u32,
    cells: u32,
    octaves: u32,
    gain: f32,
    seed: u64,
) -> Vec<f32> {
    let (w, h) = (width.max(1), height.max(1));
    let cells_x = cells.max(1);
    let cells_y = ((f64::from(cells_x) * f64::from(h) / f64::from(w)).round() as u32).max(1);
    let mut out = vec![0.0f32; w as usize * h as usize];
    let mut amplitude = 1.0f32;
    for o in 0..octaves.max(1) {
        let (px, py) = (cells_x << o, cells_y << o);
        let (sx, sy) = (px as f32 / w as f32, py as f32 / h as f32);
        let octave_seed = mix64(seed ^ u64::from(o));
        // The lattice of `value_noise` for this octave, hashed once.
        let lattice: Vec<f32> = (0..py)
            .flat_map(|j| (0..px).map(move |i| (i, j)))
            .map(|(i, j)| unit_from_hash(hash3(octave_seed, u64::from(i), u64::from(j))))
            .collect();
        let at = |i: u32, j: u32| lattice[(j * px + i) as usize];
        for y in 0..h {
            let fy = y as f32 * sy;
            let (j0, ty) = (fy as u32 % py, fy - (fy as u32) as f32);
            let j1 = (j0 + 1) % py;
            let sy_s = ty * ty * (3.0 - 2.0 * ty);
            for x in 0..w {
                let fx = x as f32 * sx;
                let (i0, tx) = (fx as u32 % px, fx - (fx as u32) as f32);
                let i1 = (i0 + 1) % px;
                let sx_s = tx * tx * (3.0 - 2.0 * tx);
                let top = at(i0, j0) + (at(i1, j0) - at(i0, j0)) * sx_s;
                let bottom = at(i0, j1) + (at(i1, j1) - at(i0, j1)) * sx_s;
                out[(y * w + x) as usize] += amplitude * (top + (bottom - top) * sy_s);
            }
        }
        amplitude *= gain;
    }
    let (lo, hi) = out
        .iter()
        .fold((f32::MAX, f32::MIN), |(lo, hi), &v| (lo.min(v), hi.max(v)));
    let span = (hi - lo).max(1e-6);
    out.iter_mut().for_each(|v| *v = (*v - lo) / span);
    out
}
