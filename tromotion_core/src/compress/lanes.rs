//! How a [`CompressedClip`] keeps its tracks in memory: in groups of four
//! lanes (structure of arrays), so the sampler dequantises, rebuilds,
//! interpolates and normalises four tracks with each instruction.
//!
//! Groups never mix properties: rotation groups first, then translation
//! groups, then scale groups, each filled in sampling order (by joint); the
//! last group of a kind may have unused lanes (0 bits, no range). The file
//! format and the builder see tracks one by one ([`AnimatedTrack`],
//! [`SegmentTrack`]); [`lay_out`] turns those into groups and
//! [`CompressedClip::track`] / [`CompressedClip::segment_track`] give them back.

use super::{AnimatedTrack, CompressedClip, SegmentTrack};
use crate::clip::TrackProperty;

/// Tracks per group.
pub(crate) const LANES: usize = 4;

/// Four tracks of one property, clip-wide.
#[derive(Clone, Copy, Debug, PartialEq, Default)]
pub(crate) struct TrackGroup {
    /// The joint of each lane (0 in unused lanes).
    pub joints: [u16; LANES],
    /// Lanes in use (1 to 4).
    pub lanes: u8,
    /// Bit `l`: lane `l` holds the frame at or before the time (glTF `STEP`).
    pub step_mask: u8,
    /// Bit `l`: lane `l` is a non-unit rotation kept raw (see [`AnimatedTrack::keep_norm`]).
    pub keep_norm_mask: u8,
    /// Bits `2l..2l+2`: lane `l`'s dropped rotation component
    /// ([`AnimatedTrack::dropped`]) as `(dropped + 1) & 3`, so 0 is `w` and
    /// a group that drops `w` in every lane is 0.
    pub dropped_codes: u8,
    /// Per component, per lane: the smallest value over the clip.
    pub min: [[f32; LANES]; 3],
    /// Per component, per lane: largest minus smallest.
    pub extent: [[f32; LANES]; 3],
}

/// Four tracks in one segment: bit rates, 8-bit ranges, where their bits start.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Default)]
pub(crate) struct LaneSegment {
    /// Per lane: the bit rate (0 in unused lanes).
    pub bits: [u8; LANES],
    /// Per component, per lane: the range start in 1/255ths of the clip range.
    pub range_min: [[u8; LANES]; 3],
    /// Per component, per lane: the range length in 1/255ths of the clip range.
    pub range_extent: [[u8; LANES]; 3],
    /// Offset of the group's first bit inside a frame of the segment.
    pub bit_in_frame: u32,
}

impl LaneSegment {
    /// Bit `l` set where lane `l` is stored raw (`f32` bits). Of the
    /// [`super::BIT_RATES`], only the raw rate has bit 5 (32) set.
    #[inline(always)]
    pub(crate) fn raw_mask(&self) -> u8 {
        let b = self.bits;
        (b[0] >> 5 & 1) | (b[1] >> 5 & 1) << 1 | (b[2] >> 5 & 1) << 2 | (b[3] >> 5 & 1) << 3
    }
}

/// Groups for `count` tracks.
#[inline]
pub(crate) fn groups_for(count: usize) -> usize {
    count.div_ceil(LANES)
}

impl CompressedClip {
    /// Groups of rotations, translations and scales.
    #[inline(always)]
    pub(crate) fn group_counts(&self) -> [usize; 3] {
        let (r, t) = (self.rotation_count as usize, self.translation_count as usize);
        [groups_for(r), groups_for(t), groups_for(self.track_count as usize - r - t)]
    }

    /// The group and lane of track `k` (sampling order).
    pub(crate) fn lane_of(&self, k: usize) -> (usize, usize) {
        let (r, t) = (self.rotation_count as usize, self.translation_count as usize);
        let [gr, gt, _] = self.group_counts();
        if k < r {
            (k / LANES, k % LANES)
        } else if k < r + t {
            (gr + (k - r) / LANES, (k - r) % LANES)
        } else {
            (gr + gt + (k - r - t) / LANES, (k - r - t) % LANES)
        }
    }

    /// Track `k` (sampling order: rotations, translations, scales, by joint).
    pub(crate) fn track(&self, k: usize) -> AnimatedTrack {
        let (g, l) = self.lane_of(k);
        let group = &self.groups[g];
        let r = self.rotation_count as usize;
        let property = if k < r {
            TrackProperty::Rotation
        } else if k < r + self.translation_count as usize {
            TrackProperty::Translation
        } else {
            TrackProperty::Scale
        };
        AnimatedTrack {
            joint: group.joints[l],
            property,
            step: group.step_mask & (1 << l) != 0,
            keep_norm: group.keep_norm_mask & (1 << l) != 0,
            dropped: (((group.dropped_codes >> (2 * l)) & 3) + 3) & 3,
            min: [group.min[0][l], group.min[1][l], group.min[2][l]],
            extent: [group.extent[0][l], group.extent[1][l], group.extent[2][l]],
        }
    }

    /// Track `k` in segment `s`.
    pub(crate) fn segment_track(&self, s: usize, k: usize) -> SegmentTrack {
        let (g, l) = self.lane_of(k);
        let ls = &self.lane_segments[s * self.groups.len() + g];
        SegmentTrack {
            bits: ls.bits[l],
            range_min: [ls.range_min[0][l], ls.range_min[1][l], ls.range_min[2][l]],
            range_extent: [ls.range_extent[0][l], ls.range_extent[1][l], ls.range_extent[2][l]],
        }
    }
}

/// Lays `tracks` (in sampling order, `rotations` then `translations` then
/// the scales) and their per-segment entries (`segment_tracks`,
/// segment-major, `tracks.len()` per segment) out in groups. Errors name
/// the rule broken (the file reader reports them as a corrupted file).
pub(crate) fn lay_out(
    tracks: &[AnimatedTrack],
    rotations: usize,
    translations: usize,
    segment_tracks: &[SegmentTrack],
) -> Result<(Vec<TrackGroup>, Vec<LaneSegment>), String> {
    let n = tracks.len();
    if rotations + translations > n {
        return Err("track counts do not match the track table".into());
    }
    let kinds = [
        (0, rotations, TrackProperty::Rotation),
        (rotations, rotations + translations, TrackProperty::Translation),
        (rotations + translations, n, TrackProperty::Scale),
    ];
    for (start, end, property) in kinds {
        if let Some(k) = (start..end).find(|&k| tracks[k].property != property) {
            return Err(format!("track {k} is out of sampling order (a {} among the {property}s)", tracks[k].property));
        }
    }
    if n == 0 {
        return if segment_tracks.is_empty() { Ok((Vec::new(), Vec::new())) } else { Err("segment track table has the wrong length".into()) };
    }
    if !segment_tracks.len().is_multiple_of(n) {
        return Err("segment track table has the wrong length".into());
    }
    // (first track, lanes) of every group, in group order.
    let mut spans = Vec::new();
    for (start, end, _) in kinds {
        let mut k = start;
        while k < end {
            let lanes = (end - k).min(LANES);
            spans.push((k, lanes));
            k += lanes;
        }
    }
    let groups = spans
        .iter()
        .map(|&(first, lanes)| {
            let mut g = TrackGroup { lanes: lanes as u8, ..Default::default() };
            for (l, t) in tracks[first..first + lanes].iter().enumerate() {
                g.joints[l] = t.joint;
                g.step_mask |= (t.step as u8) << l;
                g.keep_norm_mask |= (t.keep_norm as u8) << l;
                g.dropped_codes |= ((t.dropped + 1) & 3) << (2 * l);
                for c in 0..3 {
                    g.min[c][l] = t.min[c];
                    g.extent[c][l] = t.extent[c];
                }
            }
            g
        })
        .collect();
    let mut lane_segments = Vec::with_capacity(segment_tracks.len() / n * spans.len());
    for sts in segment_tracks.chunks(n) {
        let mut bit = 0u32;
        for &(first, lanes) in &spans {
            let mut ls = LaneSegment { bit_in_frame: bit, ..Default::default() };
            for (l, (st, t)) in sts[first..first + lanes].iter().zip(&tracks[first..first + lanes]).enumerate() {
                ls.bits[l] = st.bits;
                for c in 0..3 {
                    ls.range_min[c][l] = st.range_min[c];
                    ls.range_extent[c][l] = st.range_extent[c];
                }
                bit = bit.saturating_add(st.components(t.property) * st.bits as u32);
            }
            lane_segments.push(ls);
        }
    }
    Ok((groups, lane_segments))
}

// `LaneSegment::raw_mask` and the sampler's fast-path test rely on this:
// among the bit rates, bit 5 is set in the raw rate only.
const _: () = {
    let mut i = 0;
    while i < super::BIT_RATES.len() {
        assert!((super::BIT_RATES[i] & 32 != 0) == (super::BIT_RATES[i] == super::RAW_BITS));
        i += 1;
    }
};
