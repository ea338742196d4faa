//! What decides a character's pose: a state machine (variables, layers,
//! transitions) or a single montage player.

use crate::clip::Clip;
use crate::compress::{compress_clip, CompressError, CompressedClip, CompressionReport, CompressionSettings};
use crate::events::EventBuffer;
use crate::math::{GlamBackend, MathBackend};
use crate::montage::{Montage, MontagePlayer};
use crate::root_motion::RootMotion;
use crate::sampling::{JobError, SamplingContext};
use crate::skeleton::Skeleton;
use crate::state_machine::{StateMachine, StateMachineContext, StateMachineInstance};
use crate::transform::JointTransform;
use std::sync::Arc;

/// The motion source of a [`super::CharacterRuntime`], with its
/// per-character state and scratch.
pub enum CharacterDriver<M: MathBackend = GlamBackend> {
    /// A state machine shared by many characters, this character's instance
    /// (variables, per-layer playback) and evaluation scratch.
    StateMachine {
        /// The compiled machine.
        machine: Arc<StateMachine<M>>,
        /// This character's variables and playback.
        instance: StateMachineInstance<M>,
        /// Evaluation scratch.
        context: StateMachineContext<M>,
    },
    /// One montage (sections, loops, events) over a clip list.
    Montage {
        /// The montage.
        montage: Arc<Montage<M>>,
        /// The clips it plays (timing, events and root motion; poses too
        /// where `compressed` has no entry).
        clips: Arc<[Clip<M>]>,
        /// Per clip, the compressed form poses are sampled from
        /// ([`CharacterDriver::compressed_montage`]); empty for exact clips.
        compressed: Arc<[Option<CompressedClip>]>,
        /// Playback state (play it with [`MontagePlayer::play`]).
        player: MontagePlayer<M>,
        /// Sampling scratch.
        sampling: SamplingContext,
    },
}

impl<M: MathBackend> CharacterDriver<M> {
    /// A state machine in its initial state, with scratch for `skeleton`.
    pub fn state_machine(machine: Arc<StateMachine<M>>, skeleton: &Skeleton<M>) -> Self {
        Self::StateMachine { instance: StateMachineInstance::new(&machine), context: StateMachineContext::new(&machine, skeleton), machine }
    }
    /// A montage player on exact clips, already playing from the start.
    pub fn montage(montage: Arc<Montage<M>>, clips: Arc<[Clip<M>]>) -> Self {
        let tracks = clips.iter().map(Clip::track_count).max().unwrap_or(0);
        let mut player = MontagePlayer::new();
        player.play(&montage);
        Self::Montage { montage, clips, compressed: Arc::from(Vec::new()), player, sampling: SamplingContext::new(tracks) }
    }

    /// A montage player on compressed clips, already playing from the start:
    /// every clip is compressed with `settings` ([`compress_clip`], one
    /// shell distance for every joint) and sampled from its compressed form,
    /// except clips whose compression misses the bound or grows
    /// ([`CompressionReport::precision_met`]), which stay exact. The exact
    /// clips keep their timing, events and root-motion joint; their other
    /// pose keys are freed. Returns the driver and one report per clip.
    pub fn compressed_montage(
        montage: Arc<Montage<M>>,
        clips: &[Clip<M>],
        skeleton: &Skeleton<M>,
        settings: &CompressionSettings,
    ) -> Result<(Self, Vec<CompressionReport>), CompressError> {
        let mut compressed = Vec::with_capacity(clips.len());
        let mut reports = Vec::with_capacity(clips.len());
        let mut kept = Vec::with_capacity(clips.len());
        let root = montage.root_joint();
        for clip in clips {
            let (c, report) = compress_clip(clip, skeleton, settings)?;
            if report.precision_met && c.memory_bytes() < clip.memory_bytes() {
                kept.push(clip.with_tracks_cut(|joint| Some(joint) == root));
                compressed.push(Some(c));
            } else {
                kept.push(clip.clone());
                compressed.push(None);
            }
            reports.push(report);
        }
        let tracks = kept.iter().zip(&compressed).filter(|(_, c)| c.is_none()).map(|(k, _)| k.track_count()).max().unwrap_or(0);
        let mut player = MontagePlayer::new();
        player.play(&montage);
        Ok((Self::Montage { montage, clips: Arc::from(kept), compressed: Arc::from(compressed), player, sampling: SamplingContext::new(tracks) }, reports))
    }
    /// Advances time: transitions, clip times, events; returns the root motion.
    pub(crate) fn update(&mut self, skeleton: &Skeleton<M>, dt_seconds: f32, events: &mut EventBuffer) -> RootMotion<M> {
        match self {
            Self::StateMachine { machine, instance, .. } => instance.update(machine, skeleton, dt_seconds, events),
            Self::Montage { montage, clips, player, .. } => player.update(montage, skeleton, clips, dt_seconds, events),
        }
    }
    /// The local pose at the current time.
    pub(crate) fn evaluate(&mut self, skeleton: &Skeleton<M>, output: &mut [JointTransform<M>]) -> Result<(), JobError> {
        match self {
            Self::StateMachine { machine, instance, context } => instance.evaluate(machine, skeleton, context, output),
            Self::Montage { montage, clips, compressed, player, sampling } => {
                player.evaluate_with_compressed(montage, skeleton, clips, compressed, sampling, output)
            }
        }
    }
    /// The machine and instance, for a state machine driver.
    pub fn machine(&self) -> Option<(&StateMachine<M>, &StateMachineInstance<M>)> {
        match self {
            Self::StateMachine { machine, instance, .. } => Some((machine, instance)),
            Self::Montage { .. } => None,
        }
    }
    /// Heap bytes of per-character state and scratch, the inline part not
    /// counted (its owner counts it; shared data is not counted).
    pub fn heap_bytes(&self) -> usize {
        use core::mem::size_of;
        match self {
            Self::StateMachine { instance, context, .. } => {
                (instance.memory_bytes() - size_of::<StateMachineInstance<M>>()) + (context.memory_bytes() - size_of::<StateMachineContext<M>>())
            }
            Self::Montage { player, sampling, .. } => {
                (player.memory_bytes() - size_of::<MontagePlayer<M>>()) + (sampling.memory_bytes() - size_of::<SamplingContext>())
            }
        }
    }
}
