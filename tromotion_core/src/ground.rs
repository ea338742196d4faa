//! The ground under a character, for foot placement: a [`GroundQuery`]
//! answers "how high is the ground at `(x, z)`, and which way is up there".
//! Coordinates are world space (or whatever space the caller's
//! [`crate::character::Placement`] maps model space into), Y up, metres.

use crate::math::{GlamBackend, MathBackend};

/// Where the ground is: the height and the (upward, unit) normal of the
/// ground at `(x, z)`, or `None` where there is none (the foot is then left as
/// animated). Called twice per character per frame from the per-frame path,
/// possibly from many threads, so keep it cheap and allocation-free (a
/// heightfield lookup, a raycast into a physics engine's read-only query
/// structure).
///
/// Closures `Fn(f32, f32) -> Option<(f32, M::Vec3)>` implement it.
pub trait GroundQuery<M: MathBackend = GlamBackend>: Send + Sync + 'static {
    /// `(height, normal)` of the ground under `(x, z)`.
    fn ground(&self, x: f32, z: f32) -> Option<(f32, M::Vec3)>;
}

impl<M: MathBackend, F: Fn(f32, f32) -> Option<(f32, M::Vec3)> + Send + Sync + 'static> GroundQuery<M> for F {
    fn ground(&self, x: f32, z: f32) -> Option<(f32, M::Vec3)> {
        self(x, z)
    }
}

/// A horizontal plane at `height`.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct FlatGround {
    /// Height of the plane.
    pub height: f32,
}

impl<M: MathBackend> GroundQuery<M> for FlatGround {
    fn ground(&self, _x: f32, _z: f32) -> Option<(f32, M::Vec3)> {
        Some((self.height, M::vec3(0.0, 1.0, 0.0)))
    }
}

/// A regular grid of heights, bilinearly interpolated. Sample `(i, j)` is at
/// `origin + (i * cell_size, heights[j * width + i], j * cell_size)`; outside
/// the grid there is no ground. The normal is the interpolated surface's.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct HeightfieldGround {
    /// Position of sample `(0, 0)` as `[x, y, z]` (heights are added to `y`).
    pub origin: [f32; 3],
    /// Distance between samples along x and z, metres.
    pub cell_size: f32,
    /// Samples along x.
    pub width: usize,
    /// Samples along z.
    pub depth: usize,
    /// `width * depth` heights, row by row along z (`j * width + i`).
    pub heights: Vec<f32>,
}

impl HeightfieldGround {
    /// A heightfield sampling `height(x, z)` (x and z in the ground's space,
    /// height relative to `origin[1]`) at every grid point.
    pub fn from_fn(origin: impl Into<[f32; 3]>, cell_size: f32, width: usize, depth: usize, height: impl Fn(f32, f32) -> f32) -> Self {
        let origin = origin.into();
        let heights = (0..depth).flat_map(|j| (0..width).map(move |i| (i, j))).map(|(i, j)| height(origin[0] + i as f32 * cell_size, origin[2] + j as f32 * cell_size)).collect();
        Self { origin, cell_size, width, depth, heights }
    }
    /// The interpolated height at `(x, z)`, `None` outside the grid.
    pub fn height(&self, x: f32, z: f32) -> Option<f32> {
        self.sample(x, z).map(|(h, _)| h)
    }
    /// Height and unnormalised-then-normalised normal `[x, y, z]` at `(x, z)`.
    pub fn sample(&self, x: f32, z: f32) -> Option<(f32, [f32; 3])> {
        let (w, d) = (self.width, self.depth);
        if w < 2 || d < 2 || self.heights.len() < w.saturating_mul(d) || !(self.cell_size > 0.0) {
            return None;
        }
        let fx = (x - self.origin[0]) / self.cell_size;
        let fz = (z - self.origin[2]) / self.cell_size;
        if !(fx >= 0.0 && fz >= 0.0 && fx <= (w - 1) as f32 && fz <= (d - 1) as f32) {
            return None;
        }
        let (i, j) = ((fx as usize).min(w - 2), (fz as usize).min(d - 2));
        let (u, v) = (fx - i as f32, fz - j as f32);
        let h = |i: usize, j: usize| self.heights[j * w + i];
        let (h00, h10, h01, h11) = (h(i, j), h(i + 1, j), h(i, j + 1), h(i + 1, j + 1));
        let height = (h00 * (1.0 - u) + h10 * u) * (1.0 - v) + (h01 * (1.0 - u) + h11 * u) * v;
        let dx = ((h10 - h00) * (1.0 - v) + (h11 - h01) * v) / self.cell_size;
        let dz = ((h01 - h00) * (1.0 - u) + (h11 - h10) * u) / self.cell_size;
        let len = (dx * dx + 1.0 + dz * dz).sqrt();
        Some((self.origin[1] + height, [-dx / len, 1.0 / len, -dz / len]))
    }
}

impl<M: MathBackend> GroundQuery<M> for HeightfieldGround {
    fn ground(&self, x: f32, z: f32) -> Option<(f32, M::Vec3)> {
        self.sample(x, z).map(|(h, [nx, ny, nz])| (h, M::vec3(nx, ny, nz)))
    }
}
