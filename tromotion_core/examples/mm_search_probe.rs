//! Motion-matching search time, accelerated (bounding-box hierarchy) against
//! brute force, on synthetic databases of 10k, 50k and 200k frames of 27
//! smooth features (random walks restarted every 500 frames, like clips),
//! with queries near database frames as a running character makes them.
//! `cargo run --release -p tromotion_core --example mm_search_probe`
#[path = "support/rng.rs"]
mod rng;
use rng::Rng;
use std::time::Instant;
use tromotion_core::motion_matching::{DatabaseClip, MotionDatabase};

fn main() {
    const DIMS: usize = 27;
    println!("| frames | accelerated, from the next frame µs/query | accelerated, cold µs/query | brute force µs/query | speed-up (warm) | same result |");
    println!("|---:|---:|---:|---:|---:|---|");
    for frames in [10_000usize, 50_000, 200_000] {
        let mut rng = Rng(0x2545_f491_4f6c_dd1d);
        let mut features = Vec::with_capacity(frames * DIMS);
        let mut state = [0.0f32; DIMS];
        for f in 0..frames {
            if f % 500 == 0 {
                state.iter_mut().for_each(|s| *s = 4.0 * rng.unit() - 2.0);
            }
            for s in &mut state {
                *s += 0.1 * (rng.unit() - 0.5);
            }
            features.extend_from_slice(&state);
        }
        let clips = (0..frames / 500)
            .map(|c| DatabaseClip { name: format!("c{c}"), tags: vec![], first_frame: (c * 500) as u32, frame_count: 500, excluded_end: 60 })
            .collect();
        let db = MotionDatabase::from_normalized_features(DIMS, 60.0, clips, features).expect("database");
        // Each query near frame f, searched from f + 1 (the frame that would play next).
        let queries: Vec<(Vec<f32>, usize)> = (0..400)
            .map(|_| {
                let f = (rng.unit() * frames as f32) as usize % frames;
                (db.frame_features(f).iter().map(|v| v + 0.3 * (rng.unit() - 0.5)).collect(), (f + 1) % frames)
            })
            .collect();
        let mut scratch = Vec::new();
        let mut time = |mode: u8| {
            let mut best = f64::MAX;
            let mut results = Vec::new();
            for _ in 0..3 {
                results.clear();
                let start = Instant::now();
                for (q, next) in &queries {
                    results.push(match mode {
                        0 => db.search_brute_force(q, &[]),
                        1 => db.search_with(q, &[], None, &mut scratch),
                        _ => db.search_with(q, &[], Some(*next), &mut scratch),
                    });
                }
                best = best.min(start.elapsed().as_secs_f64() * 1e6 / queries.len() as f64);
            }
            (best, results)
        };
        let ((slow, a), (fast, b), (warm, c)) = (time(0), time(1), time(2));
        println!("| {frames} | {warm:.1} | {fast:.1} | {slow:.1} | {:.1}× | {} |", slow / warm, if a == b && b == c { "yes" } else { "NO" });
    }
}
