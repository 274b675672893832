//! A/B images, not only A/B numbers: the difference between two methods' images of the same
//! frame (same bake, camera, size, tracer and view). Differing pixels are magenta; the others
//! keep A's image, dimmed to a third so the differences stand out. What accuracy costs
//! becomes visible here: `raw2` against `texture` shows where the 2-state maps call an
//! unknown micro-triangle opaque.
//!
//! Cost: one pass over both images, `O(width · height)`, each time a frame of A or B arrives.

use egui::{Color32, ColorImage};

/// The colour of a pixel that differs.
pub const DIFFERS: Color32 = Color32::from_rgb(255, 0, 255);

/// Two images compared.
#[derive(Clone, Debug)]
pub struct AbDiff {
    /// Magenta where A and B differ, A dimmed elsewhere.
    pub image: ColorImage,
    /// Pixels that differ.
    pub differing: usize,
    /// Pixels compared.
    pub total: usize,
}

impl AbDiff {
    /// The share of pixels that differ, in `[0, 1]`.
    pub fn share(&self) -> f64 {
        self.differing as f64 / self.total.max(1) as f64
    }

    /// "N of M pixels differ (x.xx%)".
    pub fn label(&self) -> String {
        format!(
            "{} of {} pixels differ ({:.2}%)",
            self.differing,
            self.total,
            100.0 * self.share()
        )
    }
}

/// The difference of `a` and `b`; `None` when their sizes differ.
pub fn difference(a: &ColorImage, b: &ColorImage) -> Option<AbDiff> {
    if a.size != b.size {
        return None;
    }
    let mut differing = 0;
    let pixels = a
        .pixels
        .iter()
        .zip(&b.pixels)
        .map(|(pa, pb)| {
            if pa == pb {
                let [r, g, b, _] = pa.to_array();
                Color32::from_rgb(r / 3, g / 3, b / 3)
            } else {
                differing += 1;
                DIFFERS
            }
        })
        .collect();
    Some(AbDiff {
        image: ColorImage::new(a.size, pixels),
        differing,
        total: a.pixels.len(),
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn differing_pixels_are_counted_and_marked() {
        let grey = Color32::from_rgb(90, 90, 90);
        let a = ColorImage::new([3, 2], vec![grey; 6]);
        let mut b = a.clone();
        b.pixels[1] = Color32::WHITE;
        b.pixels[4] = Color32::BLACK;
        let d = difference(&a, &b).unwrap();
        assert_eq!((d.differing, d.total), (2, 6));
        assert_eq!(d.image.pixels[1], DIFFERS);
        assert_eq!(d.image.pixels[4], DIFFERS);
        assert_eq!(d.image.pixels[0], Color32::from_rgb(30, 30, 30));
        assert_eq!(d.label(), "2 of 6 pixels differ (33.33%)");
        assert_eq!(difference(&a, &a).unwrap().differing, 0);
        assert!(difference(&a, &ColorImage::new([2, 3], vec![grey; 6])).is_none());
    }
}
