//! Nearest-frame search under the database's weighted distance: brute force
//! and the bounding-box hierarchy (two levels of per-dimension boxes over
//! runs of 16 and 256 frames, after Holden's open-source Learned Motion
//! Matching demo, which uses 16 and 64: with a warm start, 256 visits a
//! quarter of the large boxes and searched 50k frames 6× faster, 48 → 7.9 µs,
//! BENCHMARKS.md). Both return the same frame for every query: the lowest
//! index among the frames of least cost.

/// Frames per small box.
pub const SMALL_BOX: usize = 16;
/// Frames per large box.
pub const LARGE_BOX: usize = 256;

/// Per-dimension bounds of runs of frames (`min`, `max`, box-major).
#[derive(Clone, Debug, Default, PartialEq)]
pub(crate) struct Boxes {
    pub min: Vec<f32>,
    pub max: Vec<f32>,
}

impl Boxes {
    /// Boxes of `size` frames over `features` (`frames × dims`, frame-major).
    pub(crate) fn new(features: &[f32], dims: usize, size: usize) -> Self {
        let frames = if dims == 0 { 0 } else { features.len() / dims };
        let count = frames.div_ceil(size);
        let mut out = Boxes { min: vec![f32::INFINITY; count * dims], max: vec![f32::NEG_INFINITY; count * dims] };
        for (f, row) in features.chunks_exact(dims.max(1)).enumerate().take(frames) {
            let b = f / size;
            for (d, &v) in row.iter().enumerate() {
                let (lo, hi) = (&mut out.min[b * dims + d], &mut out.max[b * dims + d]);
                *lo = lo.min(v);
                *hi = hi.max(v);
            }
        }
        out
    }
}

/// Features summed per chunk: the lanes of one chunk add independently (so
/// the compiler vectorises them), chunk totals add in order. Every cost and
/// bound here sums the same way, so a box's bound is never above a frame's
/// cost in it and the accelerated search returns brute force's frame.
const CHUNK: usize = 8;

/// The sum of `term(d)` over the dimensions, chunk by chunk (the lanes of
/// a chunk independent, chunk totals in order), stopping after the chunk
/// where the running total passes `best` (`>` when `strict`, else `>=`).
#[inline(always)]
fn chunked(dims: usize, best: f32, strict: bool, term: impl Fn(usize) -> f32) -> f32 {
    let mut total = 0.0f32;
    let mut start = 0;
    while start < dims {
        let end = (start + CHUNK).min(dims);
        let mut lanes = [0.0f32; CHUNK];
        for (k, lane) in lanes.iter_mut().enumerate().take(end - start) {
            *lane = term(start + k);
        }
        total += ((lanes[0] + lanes[1]) + (lanes[2] + lanes[3])) + ((lanes[4] + lanes[5]) + (lanes[6] + lanes[7]));
        if (strict && total > best) || (!strict && total >= best) {
            break;
        }
        start = end;
    }
    total
}

/// Squared distance from `query` to the box `b`, a lower bound of every
/// frame's cost in it; stops once it exceeds `best`.
#[inline]
fn box_cost(boxes: &Boxes, b: usize, dims: usize, query: &[f32], best: f32) -> f32 {
    let (lo, hi) = (&boxes.min[b * dims..(b + 1) * dims], &boxes.max[b * dims..(b + 1) * dims]);
    let query = &query[..dims];
    chunked(dims, best, true, |d| {
        let gap = (lo[d] - query[d]).max(0.0) + (query[d] - hi[d]).max(0.0);
        gap * gap
    })
}

/// Squared distance of frame `row` to `query`, stopping once it reaches `best`.
#[inline]
pub(crate) fn frame_cost(row: &[f32], query: &[f32], best: f32) -> f32 {
    let dims = row.len().min(query.len());
    let (row, query) = (&row[..dims], &query[..dims]);
    chunked(dims, best, false, |d| {
        let x = row[d] - query[d];
        x * x
    })
}

/// The best frame among `allowed` frames (`None` when none is allowed):
/// every frame's cost, in index order.
pub(crate) fn brute_force(features: &[f32], dims: usize, query: &[f32], allowed: &dyn Fn(usize) -> bool) -> Option<(usize, f32)> {
    let mut best: Option<(usize, f32)> = None;
    for (f, row) in features.chunks_exact(dims.max(1)).enumerate() {
        if !allowed(f) {
            continue;
        }
        let bound = best.map_or(f32::INFINITY, |b| b.1);
        let cost = frame_cost(row, query, bound);
        if cost < bound {
            best = Some((f, cost));
        }
    }
    best
}

/// The same result as [`brute_force`]: the large boxes are visited
/// best-first (by their lower bound), so a good frame is found early and
/// every box whose bound cannot beat it is skipped; a frame wins when its
/// `(cost, index)` is lower, so ties still go to the lowest index.
/// `order` is scratch (one entry per large box).
///
/// `start`, when given and allowed, is costed first: a good starting bound
/// (the frame after the one playing) prunes most boxes at once; the result
/// is the same with or without it.
#[allow(clippy::too_many_arguments)]
pub(crate) fn accelerated(
    features: &[f32],
    dims: usize,
    large: &Boxes,
    small: &Boxes,
    query: &[f32],
    allowed: &dyn Fn(usize) -> bool,
    start: Option<usize>,
    order: &mut Vec<(f32, u32)>,
) -> Option<(usize, f32)> {
    let frames = if dims == 0 { 0 } else { features.len() / dims };
    let large_count = frames.div_ceil(LARGE_BOX);
    let mut best: Option<(usize, f32)> =
        start.filter(|&f| f < frames && allowed(f)).map(|f| (f, frame_cost_to(&features[f * dims..(f + 1) * dims], query, f32::INFINITY)));
    let limit = best.map_or(f32::INFINITY, |b| b.1);
    order.clear();
    order.extend((0..large_count).map(|l| (box_cost(large, l, dims, query, limit), l as u32)));
    if best.is_none() {
        // Cold: best-first, so a good frame is found early.
        order.sort_unstable_by(|a, b| a.0.total_cmp(&b.0).then(a.1.cmp(&b.1)));
    }
    // Warm (a starting frame set a tight bound): most boxes are already out;
    // the rest are visited in index order, without sorting.
    let sorted = best.is_none();
    // Whether a box starting at `first` whose bound is `bound` can hold a winner.
    let may_win = |best: Option<(usize, f32)>, bound: f32, first: usize| best.is_none_or(|(bf, bc)| bound < bc || (bound == bc && first < bf));
    for &(bound, l) in order.iter() {
        let l = l as usize;
        if !may_win(best, bound, l * LARGE_BOX) {
            // Sorted by bound: no later box can win either (ties are handled per box).
            if sorted && best.is_some_and(|(_, bc)| bound > bc) {
                break;
            }
            continue;
        }
        let small_start = l * (LARGE_BOX / SMALL_BOX);
        let small_end = ((l + 1) * (LARGE_BOX / SMALL_BOX)).min(frames.div_ceil(SMALL_BOX));
        for s in small_start..small_end {
            let limit = best.map_or(f32::INFINITY, |b| b.1);
            let bound = box_cost(small, s, dims, query, limit);
            if !may_win(best, bound, s * SMALL_BOX) {
                continue;
            }
            for f in s * SMALL_BOX..((s + 1) * SMALL_BOX).min(frames) {
                if !allowed(f) {
                    continue;
                }
                let limit = best.map_or(f32::INFINITY, |b| b.1);
                let cost = frame_cost_to(&features[f * dims..(f + 1) * dims], query, limit);
                if best.is_none_or(|(bf, bc)| cost < bc || (cost == bc && f < bf)) {
                    best = Some((f, cost));
                }
            }
        }
    }
    best
}

/// Squared distance of `row` to `query`, stopping only once it exceeds
/// `best` (so an equal cost is computed in full and can win a tie).
#[inline]
fn frame_cost_to(row: &[f32], query: &[f32], best: f32) -> f32 {
    let dims = row.len().min(query.len());
    let (row, query) = (&row[..dims], &query[..dims]);
    chunked(dims, best, true, |d| {
        let x = row[d] - query[d];
        x * x
    })
}
