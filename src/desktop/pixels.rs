//! What a capture holds: enough to tell a rendered scene from a blank frame,
//! the selection flash's red, the robot's orange, and the pixels that change
//! when the robot is hidden.

/// Pixels that differ clearly between two captures of the same size.
pub fn changed_pixels(a: &[u8], b: &[u8]) -> usize {
    a.chunks_exact(3)
        .zip(b.chunks_exact(3))
        .filter(|(p, q)| p.iter().zip(q.iter()).any(|(x, y)| x.abs_diff(*y) > 24))
        .count()
}
/// How much is in a picture: enough to tell a rendered scene from a blank or
/// single-colour frame.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ImageStats {
    pub pixels: usize,
    /// Distinct colours, quantised to 5 bits a channel.
    pub distinct_colours: usize,
    /// Share of pixels that differ clearly from the most common colour.
    pub non_background: f32,
    /// Pixels of the selection flash's red.
    pub red_pixels: usize,
    /// Pixels of the robot's orange.
    pub orange_pixels: usize,
}

impl ImageStats {
    pub fn of_rgb(rgb: &[u8]) -> ImageStats {
        let mut counts = std::collections::HashMap::<u16, usize>::new();
        let mut red_pixels = 0;
        let mut orange_pixels = 0;
        for px in rgb.chunks_exact(3) {
            if px[0] >= 200 && px[1] <= 60 && px[2] <= 60 {
                red_pixels += 1;
            }
            // Lit or shaded, the arm's orange: red high, green between, blue low.
            let (r, g, b) = (i32::from(px[0]), i32::from(px[1]), i32::from(px[2]));
            if r >= 150 && g >= r * 35 / 100 && g <= r * 80 / 100 && b <= r * 35 / 100 {
                orange_pixels += 1;
            }
            let q = (u16::from(px[0] >> 3) << 10)
                | (u16::from(px[1] >> 3) << 5)
                | u16::from(px[2] >> 3);
            *counts.entry(q).or_default() += 1;
        }
        let pixels = rgb.len() / 3;
        let most = counts.values().copied().max().unwrap_or(0);
        ImageStats {
            pixels,
            distinct_colours: counts.len(),
            non_background: if pixels == 0 {
                0.0
            } else {
                1.0 - most as f32 / pixels as f32
            },
            red_pixels,
            orange_pixels,
        }
    }

    /// A frame with almost one colour, or hardly anything but the background.
    pub fn is_blank(&self) -> bool {
        self.pixels == 0 || self.distinct_colours < 16 || self.non_background < 0.05
    }
}

impl std::fmt::Display for ImageStats {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(
            f,
            "{} pixels, {} distinct colours, {:.0}% not background, {} red pixels, {} orange \
             (robot) pixels",
            self.pixels,
            self.distinct_colours,
            self.non_background * 100.0,
            self.red_pixels,
            self.orange_pixels
        )
    }
}
