//! Blend trees: blend spaces whose samples may be blend spaces again
//! (`nested`), and samples with their own playback speed (`speeds`).
//!
//! A tree runs as one blend space over its *leaves* (the clips at the ends
//! of its branches): sampling, phase synchronisation, events, root motion and
//! sync markers see a flat list of clips with weights, so nothing else
//! changes. A leaf's weight is the product of the weights along its branch,
//! each node's weights from its own variables. Like every blend space, the
//! tree is phase-synchronised: all leaves share one normalised time, and the
//! cycle lasts the weighted mean of the leaves' durations, each divided by
//! its speed (a sample at speed 2 makes the cycle twice as fast while it
//! dominates).

use super::instance::{float, Value};
use crate::blend_space::{BlendSpace, MAX_BLEND_SPACE_SAMPLES};
use crate::clip::Clip;
use crate::math::MathBackend;

/// Trees nest at most this deep (the root is depth 1).
pub const MAX_TREE_DEPTH: usize = 4;

/// A node's sample.
#[derive(Clone, Copy, Debug, PartialEq)]
pub(crate) enum Child {
    /// A leaf of the tree (index in the flat blend space).
    Leaf(u16),
    /// Another node.
    Node(u16),
}

/// One blend space of the tree. Its samples' `clip` fields index
/// `children`.
#[derive(Clone, Debug)]
pub(crate) struct TreeNode {
    pub space: BlendSpace,
    pub x: u16,
    pub y: Option<u16>,
    pub children: Vec<Child>,
}

/// A compiled blend tree (node 0 is the root).
#[derive(Clone, Debug)]
pub(crate) struct BlendTreeRt {
    pub nodes: Vec<TreeNode>,
    /// Per leaf: its playback speed multiplier.
    pub speeds: Vec<f32>,
    /// Per leaf: its position in its own node (for tools).
    pub positions: Vec<[f32; 2]>,
}

impl BlendTreeRt {
    /// The leaves' weights (summing to 1): the root's from `root_parameter`
    /// (captured with the pose), the other nodes' from `variables`.
    pub fn weights(&self, root_parameter: [f32; 2], variables: &[Value], out: &mut [f32]) {
        out.fill(0.0);
        self.node(0, 1.0, Some(root_parameter), variables, out, 0);
    }

    fn node(&self, n: usize, scale: f32, parameter: Option<[f32; 2]>, variables: &[Value], out: &mut [f32], depth: usize) {
        let Some(node) = self.nodes.get(n) else { return };
        if depth >= MAX_TREE_DEPTH {
            return;
        }
        let parameter = parameter.unwrap_or_else(|| [float(variables, node.x), node.y.map_or(0.0, |y| float(variables, y))]);
        let mut weights = [0.0f32; MAX_BLEND_SPACE_SAMPLES];
        let weights = &mut weights[..node.space.samples().len()];
        node.space.weights(parameter, weights);
        for (sample, &w) in node.space.samples().iter().zip(weights.iter()) {
            if w <= 0.0 {
                continue;
            }
            match node.children.get(sample.clip) {
                Some(Child::Leaf(i)) => {
                    if let Some(o) = out.get_mut(*i as usize) {
                        *o += scale * w;
                    }
                }
                Some(Child::Node(k)) => self.node(*k as usize, scale * w, None, variables, out, depth + 1),
                None => {}
            }
        }
    }

    /// The cycle length for leaf `weights`: Σ wᵢ · durationᵢ / speedᵢ.
    pub fn cycle_duration<M: MathBackend>(&self, space: &BlendSpace, clips: &[Clip<M>], weights: &[f32]) -> f32 {
        // (w · d) / v: a weight of 0 stays 0 whatever the speed.
        space.samples().iter().zip(weights).zip(&self.speeds).map(|((s, w), v)| w * clips[s.clip].duration_seconds() / v).filter(|x| x.is_finite()).sum()
    }
}

/// A blend-space state's leaf weights: through its tree when it has one,
/// else its space at `parameter`.
pub(crate) fn leaf_weights(space: &BlendSpace, tree: Option<&BlendTreeRt>, parameter: [f32; 2], variables: &[Value], out: &mut [f32]) {
    match tree {
        Some(t) => t.weights(parameter, variables, out),
        None => space.weights(parameter, out),
    }
}

/// A blend-space state's cycle length for leaf `weights`.
pub(crate) fn cycle_duration<M: MathBackend>(space: &BlendSpace, tree: Option<&BlendTreeRt>, clips: &[Clip<M>], weights: &[f32]) -> f32 {
    match tree {
        Some(t) => t.cycle_duration(space, clips, weights),
        None => crate::blend_space::blended_duration(space, clips, weights),
    }
}
