use super::*;
use crate::clip::RawClip;
use crate::GlamBackend;

/// A deterministic generator (xorshift).
struct Rng(u64);
impl Rng {
    fn unit(&mut self) -> f32 {
        self.0 ^= self.0 << 13;
        self.0 ^= self.0 >> 7;
        self.0 ^= self.0 << 17;
        (self.0 >> 40) as f32 / (1u64 << 24) as f32
    }
}

/// A database of `frames` frames of `dims` random-walk features (smooth, like motion).
fn synthetic(frames: usize, dims: usize, clips: usize) -> MotionDatabase {
    let mut rng = Rng(0x9e37_79b9_7f4a_7c15);
    let mut features = Vec::with_capacity(frames * dims);
    let mut state = vec![0.0f32; dims];
    for f in 0..frames {
        if f % (frames / clips).max(1) == 0 {
            state.iter_mut().for_each(|s| *s = 4.0 * rng.unit() - 2.0);
        }
        for s in &mut state {
            *s += 0.1 * (rng.unit() - 0.5);
        }
        features.extend_from_slice(&state);
    }
    let per = frames / clips;
    let clips = (0..clips)
        .map(|c| DatabaseClip {
            name: format!("c{c}"),
            tags: if c % 3 == 0 { vec!["crouch".into()] } else { vec![] },
            first_frame: (c * per) as u32,
            frame_count: per as u32,
            excluded_end: 5,
        })
        .collect();
    MotionDatabase::from_parts(dims, 60.0, clips, features, vec![0.0; dims], vec![1.0; dims])
}

#[test]
fn accelerated_search_equals_brute_force_on_every_query() {
    let db = synthetic(20_000, 27, 40);
    let mut rng = Rng(7);
    let mut query = vec![0.0f32; 27];
    for k in 0..300 {
        match k % 3 {
            // Random points, near database frames, and exactly on them.
            0 => query.iter_mut().for_each(|q| *q = 6.0 * rng.unit() - 3.0),
            1 => {
                let f = (rng.unit() * 20_000.0) as usize % 20_000;
                query.copy_from_slice(db.frame_features(f));
                query.iter_mut().for_each(|q| *q += 0.05 * (rng.unit() - 0.5));
            }
            _ => {
                let f = (rng.unit() * 20_000.0) as usize % 20_000;
                query.copy_from_slice(db.frame_features(f));
            }
        }
        let mut scratch = Vec::new();
        for exclude in [&[][..], &["crouch"][..]] {
            let (a, b) = (db.search(&query, exclude), db.search_brute_force(&query, exclude));
            assert_eq!(a, b, "query {k}, exclude {exclude:?}");
            // Any starting frame (allowed or not, near or far) gives the same result.
            let start = (rng.unit() * 20_000.0) as usize % 20_000;
            assert_eq!(db.search_with(&query, exclude, Some(start), &mut scratch), b, "query {k} from {start}");
            let (f, _) = a.unwrap();
            let (c, _) = db.frame_clip(f).unwrap();
            assert!(!exclude.contains(&"crouch") || db.clips()[c].tags.is_empty(), "excluded tags are not returned");
            let local = f as u32 - db.clips()[c].first_frame;
            assert!(local + db.clips()[c].excluded_end < db.clips()[c].frame_count, "clip ends are not returned");
        }
    }
    // Wrong lengths and non-finite queries find nothing.
    assert_eq!(db.search(&query[..5], &[]), None);
    query[3] = f32::NAN;
    assert_eq!(db.search(&query, &[]), None);
}

/// The demo's clips, looping, with their tags.
fn demo() -> (crate::Skeleton, Vec<Clip>) {
    let path = concat!(env!("CARGO_MANIFEST_DIR"), "/../assets/demo/character.glb");
    let import = crate::gltf::import_file::<GlamBackend>(path, &Default::default()).unwrap();
    let skeleton = import.skeletons[0].skeleton.clone();
    let clips = import
        .clips
        .iter()
        .map(|c| {
            let mut raw: RawClip = c.clip.to_raw();
            raw.loop_mode = LoopMode::Repeat;
            raw.build(skeleton.joint_count()).unwrap()
        })
        .collect();
    (skeleton, clips)
}

#[test]
fn a_database_of_the_demo_clips_finds_each_frame_and_tells_walking_from_running() {
    let (skeleton, clips) = demo();
    let by = |n: &str| clips.iter().find(|c| c.name() == n).unwrap();
    let set = [(by("Idle"), &["idle"][..]), (by("Walk"), &["locomotion"][..]), (by("Run"), &["locomotion"][..])];
    let db = MotionDatabase::build(&skeleton, &set, &DatabaseSettings::default()).unwrap();
    assert_eq!(db.feature_count(), 6 + 6 + 3 + 6 + 6);
    let expected: usize = set.iter().map(|(c, _)| (c.duration_seconds() * 60.0).floor() as usize + 1).sum();
    assert_eq!(db.frame_count(), expected);
    assert!(expected > 200);
    // Every frame's own features find a frame of the same clip at (nearly) the same time.
    for f in (0..db.frame_count()).step_by(7) {
        let (found, cost) = db.search(db.frame_features(f), &[]).unwrap();
        assert_eq!(db.search_brute_force(db.frame_features(f), &[]), Some((found, cost)));
        assert_eq!(db.frame_clip(found).unwrap().0, db.frame_clip(f).unwrap().0, "frame {f} found {found}");
        assert!(cost <= 1e-6 || found != f);
    }
    // Excluding locomotion leaves Idle.
    let walk_frame = db.clips()[1].first_frame as usize + 10;
    let (f, _) = db.search(db.frame_features(walk_frame), &["locomotion"]).unwrap();
    assert_eq!(db.clips()[db.frame_clip(f).unwrap().0].name, "Idle");
    // Bytes per frame: the features and their boxes (2 bounds per 16 and per
    // 64 frames), plus a fixed part (normalisation, clip table).
    let frames = db.frame_count() as f32;
    let per_frame = db.memory_bytes() as f32 / frames;
    assert!(per_frame < 4.0 * 27.0 * (1.0 + 2.0 / 16.0 + 2.0 / 64.0) + 4096.0 / frames, "{per_frame} bytes per frame");
}

#[test]
fn bad_settings_are_typed_errors() {
    let (skeleton, clips) = demo();
    let set = [(&clips[0], &[][..])];
    let bad = DatabaseSettings { left_foot: "paw.L".into(), ..Default::default() };
    let e = MotionDatabase::build(&skeleton, &set, &bad).unwrap_err().to_string();
    assert!(e.contains("joint 'paw.L' (left_foot) is not in the skeleton; valid joints:") && e.contains("foot.L"), "{e}");
    let bad = DatabaseSettings { trajectory_frames: vec![], ..Default::default() };
    assert!(matches!(MotionDatabase::build(&skeleton, &set, &bad), Err(MotionMatchingError::BadSetting { what: "trajectory_frames", .. })));
    let bad = DatabaseSettings { sample_rate_hz: f32::NAN, ..Default::default() };
    assert!(matches!(MotionDatabase::build(&skeleton, &set, &bad), Err(MotionMatchingError::BadSetting { what: "sample_rate_hz", .. })));
}

#[test]
fn database_files_round_trip_and_broken_files_are_typed_errors() {
    let (skeleton, clips) = demo();
    let set = [(&clips[0], &["idle"][..]), (&clips[1], &["locomotion"][..])];
    let db = MotionDatabase::build(&skeleton, &set, &DatabaseSettings::default()).unwrap();
    let bytes = db.to_bytes();
    assert_eq!(MotionDatabase::from_bytes(&bytes).unwrap(), db);
    assert_eq!(MotionDatabase::from_bytes(b"nope"), Err(DatabaseFileError::BadMagic));
    // Every truncation is an error.
    for cut in (0..bytes.len()).step_by(97) {
        assert!(MotionDatabase::from_bytes(&bytes[..cut]).is_err(), "cut at {cut}");
    }
    // A flipped byte fails the checksum; a re-sealed one the consistency checks or reads fine.
    let mut bad = bytes.clone();
    bad[40] ^= 0xff;
    assert_eq!(MotionDatabase::from_bytes(&bad), Err(DatabaseFileError::Checksum));
    let mut version = bytes.clone();
    version[8] = 9;
    assert!(matches!(MotionDatabase::from_bytes(&version), Err(DatabaseFileError::UnsupportedVersion { found: 9, .. })));
}
