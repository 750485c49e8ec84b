//! Dataset statistics: the distribution of the object's position in each camera (thesis
//! Figures 3.1 and 3.2).

use h2oca_geometry::Vec3;
use serde::Serialize;

/// Counts of values in `bins` equal bins over `[lo, hi]` (the last bin includes `hi`).
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Histogram {
    pub lo: f64,
    pub hi: f64,
    pub counts: Vec<u64>,
}

impl Histogram {
    pub fn new(lo: f64, hi: f64, bins: usize) -> Self {
        Self {
            lo,
            hi,
            counts: vec![0; bins.max(1)],
        }
    }

    pub fn bin_width(&self) -> f64 {
        (self.hi - self.lo) / self.counts.len() as f64
    }

    /// Adds `x` (values outside `[lo, hi]` go to the end bins).
    pub fn add(&mut self, x: f64) {
        let n = self.counts.len();
        let k = ((x - self.lo) / self.bin_width()).floor();
        let k = if k.is_nan() {
            0
        } else {
            (k.max(0.0) as usize).min(n - 1)
        };
        self.counts[k] += 1;
    }

    /// The edges of bin `k`.
    pub fn edges(&self, k: usize) -> (f64, f64) {
        let w = self.bin_width();
        (self.lo + w * k as f64, self.lo + w * (k + 1) as f64)
    }
}

pub const COMPONENTS: [&str; 3] = ["x", "y", "z"];

/// The object's position seen by one camera.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct CameraPositions {
    pub camera: usize,
    pub frames: u64,
    /// One histogram per component, on ranges shared by all cameras.
    pub histograms: Vec<Histogram>,
    /// Per component: frames with a negative value, and with a value of zero or more.
    pub signs: Vec<[u64; 2]>,
}

/// Histograms of the object positions of each camera, `bins` bins over a range shared by all
/// cameras (the data's extent, rounded out to 10 cm).
pub fn object_positions(per_camera: &[(usize, Vec<Vec3>)], bins: usize) -> Vec<CameraPositions> {
    let mut lo = Vec3::repeat(f64::INFINITY);
    let mut hi = Vec3::repeat(f64::NEG_INFINITY);
    for p in per_camera.iter().flat_map(|(_, ps)| ps) {
        lo = lo.inf(p);
        hi = hi.sup(p);
    }
    let range = |c: usize| {
        if lo[c] > hi[c] {
            return (-1.0, 1.0);
        }
        let (a, b) = ((lo[c] * 10.0).floor() / 10.0, (hi[c] * 10.0).ceil() / 10.0);
        if b > a { (a, b) } else { (a - 0.5, b + 0.5) }
    };
    per_camera
        .iter()
        .map(|(camera, positions)| {
            let mut histograms: Vec<Histogram> = (0..3)
                .map(|c| {
                    let (a, b) = range(c);
                    Histogram::new(a, b, bins)
                })
                .collect();
            let mut signs = vec![[0u64; 2]; 3];
            for p in positions {
                for c in 0..3 {
                    histograms[c].add(p[c]);
                    signs[c][usize::from(p[c] >= 0.0)] += 1;
                }
            }
            CameraPositions {
                camera: *camera,
                frames: positions.len() as u64,
                histograms,
                signs,
            }
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn counts_and_signs() {
        let a = vec![
            Vec3::new(-0.5, 0.2, 2.0),
            Vec3::new(0.5, -0.2, 3.0),
            Vec3::new(0.0, 0.0, 2.5),
        ];
        let stats = object_positions(&[(0, a.clone()), (1, a[..1].to_vec())], 4);
        assert_eq!(stats[0].frames, 3);
        assert_eq!(stats[0].signs[0], [1, 2]);
        assert_eq!(stats[0].signs[2], [0, 3]);
        let hx = &stats[0].histograms[0];
        assert_eq!((hx.lo, hx.hi), (-0.5, 0.5));
        assert_eq!(hx.counts, vec![1, 0, 1, 1]);
        assert_eq!(stats[1].histograms[2].counts.iter().sum::<u64>(), 1);
        // Shared ranges across cameras.
        assert_eq!(stats[1].histograms[2].lo, stats[0].histograms[2].lo);
    }
}
