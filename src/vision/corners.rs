//! Shi-Tomasi corners (thesis eq. 4.64): the smaller eigenvalue of the gradient structure
//! matrix `G = Σ_W [gx², gx·gy; gx·gy, gy²]` over a square window `W`,
//! `λ_min = (a + c)/2 − √(((a − c)/2)² + b²)`, with the window sums taken by running column
//! sums (thesis Fig. 4.37-4.40) so the cost per pixel does not depend on the window size.
//! Gradients are central differences `gx = (I(x+1, y) − I(x−1, y)) / 2`.

use super::GrayImage;

/// A detected corner: pixel and `λ_min` (grey levels² summed over the window).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Corner {
    pub x: u32,
    pub y: u32,
    pub score: f32,
}

/// `λ_min` for every pixel with the window `(2·radius + 1)²` centred on it; zero where the
/// window and its gradients do not fit in the image (within `radius + 1` of the border).
pub fn min_eigenvalue_map(img: &GrayImage, radius: u32) -> Vec<f32> {
    let (w, h) = (img.width as usize, img.height as usize);
    let r = radius as usize;
    let mut out = vec![0.0f32; w * h];
    if w < 2 * r + 3 || h < 2 * r + 3 {
        return out;
    }
    let px = |x: usize, y: usize| f32::from(img.data[y * w + x]);
    // Products of gradients, zero on the one-pixel border.
    let mut prod = vec![[0.0f32; 3]; w * h];
    for y in 1..h - 1 {
        for x in 1..w - 1 {
            let gx = 0.5 * (px(x + 1, y) - px(x - 1, y));
            let gy = 0.5 * (px(x, y + 1) - px(x, y - 1));
            prod[y * w + x] = [gx * gx, gx * gy, gy * gy];
        }
    }
    // Running column sums over rows [y − r, y + r], then a running sum along each row.
    let mut column = vec![[0.0f32; 3]; w];
    let add = |acc: &mut [f32; 3], v: &[f32; 3], sign: f32| {
        (0..3).for_each(|k| acc[k] += sign * v[k]);
    };
    for y in 1..=2 * r + 1 {
        for x in 0..w {
            let v = prod[y * w + x];
            add(&mut column[x], &v, 1.0);
        }
    }
    let (lo, hi) = (r + 1, h - r - 1);
    for cy in lo..hi {
        if cy > lo {
            for x in 0..w {
                let (old, new) = (prod[(cy - r - 1) * w + x], prod[(cy + r) * w + x]);
                add(&mut column[x], &old, -1.0);
                add(&mut column[x], &new, 1.0);
            }
        }
        let mut sum = [0.0f32; 3];
        for c in &column[1..=2 * r + 1] {
            add(&mut sum, c, 1.0);
        }
        for cx in r + 1..w - r - 1 {
            if cx > r + 1 {
                let (old, new) = (column[cx - r - 1], column[cx + r]);
                add(&mut sum, &old, -1.0);
                add(&mut sum, &new, 1.0);
            }
            let [a, b, c] = sum;
            let half_trace = 0.5 * (a + c);
            let d = (0.25 * (a - c) * (a - c) + b * b).sqrt();
            out[cy * w + cx] = (half_trace - d).max(0.0);
        }
    }
    out
}

/// Corners: local maxima of [`min_eigenvalue_map`] over `(2·min_distance + 1)²`, above
/// `threshold`, strongest first, at most `max_corners`.
pub fn shi_tomasi(
    img: &GrayImage,
    radius: u32,
    threshold: f32,
    min_distance: u32,
    max_corners: usize,
) -> Vec<Corner> {
    let map = min_eigenvalue_map(img, radius);
    let (w, h) = (img.width as i64, img.height as i64);
    let m = i64::from(min_distance.max(1));
    let mut found = Vec::new();
    for y in 0..h {
        for x in 0..w {
            let s = map[(y * w + x) as usize];
            if s <= threshold {
                continue;
            }
            let is_max = (-m..=m).all(|dy| {
                (-m..=m).all(|dx| {
                    let (u, v) = (x + dx, y + dy);
                    if (dx == 0 && dy == 0) || u < 0 || v < 0 || u >= w || v >= h {
                        return true;
                    }
                    let o = map[(v * w + u) as usize];
                    // Ties go to the first in raster order.
                    o < s || (o == s && (dy, dx) > (0, 0))
                })
            });
            if is_max {
                found.push(Corner {
                    x: x as u32,
                    y: y as u32,
                    score: s,
                });
            }
        }
    }
    found.sort_by(|a, b| b.score.total_cmp(&a.score));
    found.truncate(max_corners);
    found
}

/// The best-scoring pixel of `map` (width `width`) in `[x0, x1) × [y0, y1)`, if above
/// `threshold` (the thesis's search for a new landmark in a 50 × 100 window).
pub fn best_in_window(map: &[f32], width: u32, window: [u32; 4], threshold: f32) -> Option<Corner> {
    let [x0, y0, x1, y1] = window;
    let h = map.len() as u32 / width.max(1);
    let mut best: Option<Corner> = None;
    for y in y0..y1.min(h) {
        for x in x0..x1.min(width) {
            let s = map[(y * width + x) as usize];
            if s > threshold && best.is_none_or(|b| s > b.score) {
                best = Some(Corner { x, y, score: s });
            }
        }
    }
    best
}

#[cfg(test)]
mod tests {
    use super::*;

    /// λ_min by direct summation, for comparison.
    fn direct(img: &GrayImage, x: usize, y: usize, r: usize) -> f32 {
        let w = img.width as usize;
        let px = |x: usize, y: usize| f32::from(img.data[y * w + x]);
        let (mut a, mut b, mut c) = (0.0, 0.0, 0.0);
        for v in y - r..=y + r {
            for u in x - r..=x + r {
                let gx = 0.5 * (px(u + 1, v) - px(u - 1, v));
                let gy = 0.5 * (px(u, v + 1) - px(u, v - 1));
                (a, b, c) = (a + gx * gx, b + gx * gy, c + gy * gy);
            }
        }
        0.5 * (a + c) - (0.25 * (a - c) * (a - c) + b * b).sqrt()
    }

    fn square_image() -> GrayImage {
        let mut img = GrayImage::new(40, 30, 20);
        for y in 10..20 {
            for x in 12..25 {
                img.set(x, y, 200);
            }
        }
        img
    }

    #[test]
    fn running_sums_equal_direct_sums() {
        let mut img = square_image();
        (0..img.data.len())
            .for_each(|i| img.data[i] = img.data[i].wrapping_add((i * 37 % 23) as u8));
        let map = min_eigenvalue_map(&img, 3);
        for (x, y) in [(4, 4), (12, 10), (20, 15), (35, 25), (24, 19)] {
            let want = direct(&img, x, y, 3).max(0.0);
            let got = map[y * 40 + x];
            assert!(
                (got - want).abs() <= 1e-3 * want.max(1.0),
                "({x},{y}): {got} vs {want}"
            );
        }
        assert_eq!(map[0], 0.0);
        assert_eq!(map[3 * 40 + 3], 0.0);
    }

    #[test]
    fn the_four_corners_of_a_square_are_found_and_edges_are_not() {
        let corners = shi_tomasi(&square_image(), 2, 1000.0, 3, 10);
        assert_eq!(corners.len(), 4, "{corners:?}");
        for (cx, cy) in [(12, 10), (24, 10), (12, 19), (24, 19)] {
            assert!(
                corners
                    .iter()
                    .any(|c| (c.x as i32 - cx).abs() <= 1 && (c.y as i32 - cy).abs() <= 1),
                "no corner near ({cx},{cy}): {corners:?}"
            );
        }
        let map = min_eigenvalue_map(&square_image(), 2);
        assert!(
            map[15 * 40 + 12] < 0.01 * corners[3].score,
            "edge scored like a corner"
        );
        let best = best_in_window(&map, 40, [0, 0, 18, 15], 0.0).expect("a corner top-left");
        assert!((best.x as i32 - 12).abs() <= 1 && (best.y as i32 - 10).abs() <= 1);
    }
}
