//! A state machine playing compressed clips: [`StateMachine::compress_clips`].

use super::compile::{assign_cursor_slots, MotionRt, StateMachine};
use crate::accumulate::compressed_track_bits;
use crate::compress::{compress_clip_with_shells, CompressError, CompressedClip, CompressionReport, CompressionSettings};
use crate::math::MathBackend;
use crate::skeleton::Skeleton;

impl<M: MathBackend> StateMachine<M> {
    /// Compresses every clip the machine plays (additive copies included)
    /// with `settings` and samples poses from the compressed forms from now
    /// on ([`crate::compress`]: a fraction of the bytes, within
    /// `settings.precision_m` of the exact clip on every joint's shell).
    /// Events, float curves, durations, sync markers and root motion keep
    /// coming from the exact clips, which the machine keeps. A clip whose
    /// compression misses the bound ([`CompressionReport::precision_met`]
    /// false: for instance a bound below what `f32` frames hold through the
    /// hierarchy) or takes more bytes than the exact clip stays exact.
    /// Cubic-spline tracks compress too (kept as their Hermite keys when
    /// frames of them cost more; see [`crate::compress`]). Returns
    /// one report per clip, in the machine's clip order
    /// ([`StateMachine::compressed_clip`] says which clips are compressed).
    ///
    /// Call it once, after building the machine and before sharing it
    /// (compression takes milliseconds to seconds per clip), and make the
    /// [`super::StateMachineContext`]s after it: compressed clips need no key
    /// cursors, so contexts shrink (an older context is refused with
    /// [`crate::JobError::LengthMismatch`]). Instances made before still work. `skeleton` must be the one
    /// the machine was built for. [`StateMachine::compress_clips_with_shells`]
    /// takes a shell distance per joint (for a skinned character,
    /// [`crate::gltf::shell_distances`], so the bound holds on the mesh).
    pub fn compress_clips(&mut self, skeleton: &Skeleton<M>, settings: &CompressionSettings) -> Result<Vec<CompressionReport>, CompressError> {
        self.compress_clips_with_shells(skeleton, settings, &vec![settings.shell_distance_m; skeleton.joint_count()])
    }

    /// [`StateMachine::compress_clips`] with a shell distance per joint
    /// (`shells[j]`, model units).
    pub fn compress_clips_with_shells(
        &mut self,
        skeleton: &Skeleton<M>,
        settings: &CompressionSettings,
        shells: &[f32],
    ) -> Result<Vec<CompressionReport>, CompressError> {
        if self.exact_tracks_dropped {
            return Err(CompressError::ExactTracksDropped);
        }
        let mut compressed = Vec::with_capacity(self.clips.len());
        let mut reports = Vec::with_capacity(self.clips.len());
        for clip in &self.clips {
            let (c, report) = compress_clip_with_shells(clip, skeleton, settings, shells)?;
            let worth_it = report.precision_met && c.memory_bytes() < clip.memory_bytes();
            compressed.push(worth_it.then_some(c));
            reports.push(report);
        }
        self.use_compressed_clips(compressed);
        Ok(reports)
    }

    /// Samples poses from `clips` (one per machine clip, in
    /// [`StateMachine::clips`] order, each compressed from that clip:
    /// for clips compressed ahead of time, e.g. read from files) instead of
    /// the exact clips. A clip whose name or joint count does not match is
    /// refused with the offending name, and nothing changes.
    pub fn set_compressed_clips(&mut self, clips: Vec<CompressedClip>) -> Result<(), String> {
        if clips.len() != self.clips.len() {
            return Err(format!("{} compressed clips for a machine that plays {}", clips.len(), self.clips.len()));
        }
        for (c, exact) in clips.iter().zip(&self.clips) {
            if c.name() != exact.name() || c.joint_count() != self.joint_count {
                return Err(format!(
                    "compressed clip '{}' ({} joints) does not match machine clip '{}' ({} joints); compress the machine's own clips, in its clip order",
                    c.name(),
                    c.joint_count(),
                    exact.name(),
                    self.joint_count
                ));
            }
        }
        if self.exact_tracks_dropped {
            return Err("the machine's exact tracks were dropped (drop_exact_tracks): compile it again to give it other compressed clips".into());
        }
        self.use_compressed_clips(clips.into_iter().map(Some).collect());
        Ok(())
    }

    fn use_compressed_clips(&mut self, clips: Vec<Option<CompressedClip>>) {
        self.compressed_bits = clips.iter().map(|c| c.as_ref().map_or_else(Vec::new, |c| compressed_track_bits(c, self.joint_count))).collect();
        // Compressed clips need no key cursors: contexts shrink.
        let exact = &self.clips;
        self.cursor_count = assign_cursor_slots(&mut self.layers, |c| match clips.get(c) {
            Some(Some(_)) => 0,
            _ => exact.get(c).map_or(0, |x| x.track_count()),
        });
        self.compressed = clips;
    }

    /// The compressed form machine clip `index` ([`StateMachine::clips`]
    /// order) is sampled from, if any.
    pub fn compressed_clip(&self, index: usize) -> Option<&CompressedClip> {
        self.compressed.get(index).and_then(Option::as_ref)
    }

    /// Goes back to sampling the exact clips (exact playback, tests); make
    /// new contexts after it, as after [`StateMachine::compress_clips`].
    /// Refused (nothing changes) after [`StateMachine::drop_exact_tracks`]:
    /// the exact poses are gone; compile the machine again for them.
    pub fn use_exact_clips(&mut self) -> Result<(), ExactTracksDropped> {
        if self.exact_tracks_dropped {
            return Err(ExactTracksDropped);
        }
        self.use_compressed_clips(Vec::new());
        Ok(())
    }

    /// Frees the exact pose keys of every clip the machine samples from a
    /// compressed form (after [`StateMachine::compress_clips`] or
    /// [`StateMachine::set_compressed_clips`]), so the machine holds the
    /// compressed clips instead of both. What the machine still reads from
    /// the exact clips stays: durations, events, float curves, sync markers,
    /// and every track of the joints root motion is taken from. The other
    /// tracks keep their first key only (so [`StateMachine::clips`] then
    /// samples to a still pose on those joints). Clips kept exact (their
    /// compression missed the bound) keep everything. Returns the bytes
    /// freed. Afterwards [`StateMachine::use_exact_clips`] is refused.
    pub fn drop_exact_tracks(&mut self) -> usize {
        let mut roots: Vec<usize> = Vec::new();
        for state in self.layers.iter().flat_map(|l| l.states.iter()) {
            match &state.motion {
                MotionRt::Clip { montage, .. } => roots.extend(montage.root_joint),
                MotionRt::BlendSpace { motions, .. } => roots.extend(motions.iter().map(|m| m.joint)),
                MotionRt::Empty | MotionRt::Matching(_) => {}
            }
        }
        let mut freed = 0;
        for (clip, compressed) in self.clips.iter_mut().zip(&self.compressed) {
            if compressed.is_some() {
                let cut = clip.with_tracks_cut(|joint| roots.contains(&joint));
                freed += clip.memory_bytes().saturating_sub(cut.memory_bytes());
                *clip = cut;
            }
        }
        self.exact_tracks_dropped = freed > 0 || self.exact_tracks_dropped;
        freed
    }

    /// True when poses are sampled from compressed clips.
    pub fn uses_compressed_clips(&self) -> bool {
        self.compressed.iter().any(Option::is_some)
    }

    /// The compressed clips poses are sampled from (empty when exact).
    pub fn compressed_clips(&self) -> impl Iterator<Item = &CompressedClip> {
        self.compressed.iter().flatten()
    }
}

/// [`StateMachine::use_exact_clips`] after [`StateMachine::drop_exact_tracks`]:
/// the exact pose keys are gone. Compile the machine again from its clips to
/// play them exactly.
#[derive(Clone, Copy, Debug, PartialEq, Eq, thiserror::Error)]
#[error("the machine's exact pose tracks were dropped (drop_exact_tracks); compile the machine again to play its clips exactly")]
pub struct ExactTracksDropped;
