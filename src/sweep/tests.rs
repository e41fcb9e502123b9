use super::*;
use crate::config::Scene;
use std::path::Path;

fn scene() -> Scene {
    Scene::from_toml_str(Scene::DEFAULT_TOML, &[]).expect("default scene")
}

fn paper_manifest() -> Manifest {
    let s = scene();
    Manifest::new(LatticeSpec::paper(Region::ALL.to_vec(), &s), &s).expect("manifest")
}

#[test]
fn lattice_counts_per_region_with_the_default_spacings() {
    let m = paper_manifest();
    let c = m.counts();
    println!("points: {} in all, per region {c:?}", m.points.len());
    // A: y0 ∈ {0.1, 0.5, 1, 1.5, 2} × z0 ∈ {0, 0.5, …, 2} = 25;
    // B: [2,4]×[0,4] at h = 1 (3 × 5) + [0,2]×[2,4] (y0 ∈ {0.1, 1, 2} × 3) − 3 shared = 21;
    // C likewise at h = 2: 21; A∩B and B∩C share 5 points each.
    assert_eq!(c[&Region::A], 25);
    assert_eq!(c[&Region::B], 21);
    assert_eq!(c[&Region::C], 21);
    assert_eq!(m.points.len(), 25 + 21 + 21 - 5 - 5);
    // no y0 = 0 point; every point inside its regions; |x| = 80 exactly at y0 = 0.1
    for p in &m.points {
        assert!(p.y0 > 0.0);
        for r in p.weights.keys() {
            assert!(r.contains(p.y0, p.z0), "{} not in {r}", p.id);
        }
        let want = if (p.y0 - 0.1).abs() < 1e-12 {
            80.0
        } else {
            40.0
        };
        assert_eq!((p.x0, p.x_end), (-want, want), "{}", p.id);
    }
    let ids: BTreeSet<&str> = m.points.iter().map(|p| p.id.as_str()).collect();
    assert_eq!(ids.len(), m.points.len(), "ids are unique");
    // crossing with Ca and ν multiplies the points
    let s = scene();
    let mut spec = LatticeSpec::paper(vec![Region::A], &s);
    spec.capillaries = vec![10.0, 50.0];
    spec.reduced_volumes = vec![0.9, 0.95, 0.99];
    assert_eq!(
        Manifest::new(spec, &s).expect("crossed").points.len(),
        6 * 25
    );
}

use std::collections::BTreeSet;

#[test]
fn trapezoid_weights_integrate_bilinear_moments_exactly() {
    // ∫∫ y (1 + z) over each region; the y0 = 0 nodes left out contribute 0 (factor y)
    let m = paper_manifest();
    let exact = |r: Region| -> f64 {
        r.rects()
            .iter()
            .map(|q| {
                let iy = 0.5 * (q.y.1 * q.y.1 - q.y.0 * q.y.0);
                let iz = (q.z.1 - q.z.0) + 0.5 * (q.z.1 * q.z.1 - q.z.0 * q.z.0);
                iy * iz
            })
            .sum()
    };
    for r in Region::ALL {
        let got: f64 = m
            .points
            .iter()
            .filter_map(|p| p.weights.get(&r).map(|w| w * p.y0 * (1.0 + p.z0)))
            .sum();
        println!("region {r}: Σ w y0 (1 + z0) = {got}, exact {}", exact(r));
        assert!((got - exact(r)).abs() < 1e-9 * exact(r), "{r}: {got}");
    }
    assert_eq!(trapezoid_weights(&[0.0, 0.1, 0.5]), vec![0.05, 0.25, 0.2]);
}

#[test]
fn two_shards_cover_the_lattice_exactly_once() {
    let m = paper_manifest();
    for n in [1, 2, 3, 7] {
        let mut seen = vec![0usize; m.points.len()];
        for k in 1..=n {
            let shard = Shard::parse(&format!("{k}/{n}")).expect("valid shard");
            for (i, hits) in seen.iter_mut().enumerate() {
                if shard.contains(i) {
                    *hits += 1;
                }
            }
        }
        assert!(seen.iter().all(|&h| h == 1), "{n} shards: {seen:?}");
    }
}

#[test]
fn bad_shard_specs_are_clear_errors() {
    for (text, needle) in [
        ("0/2", "1-based"),
        ("3/2", "1..=2"),
        ("1/0", "at least 1"),
        ("a/2", "whole number"),
        ("2", "no `/`"),
    ] {
        let e = Shard::parse(text).expect_err(text).to_string();
        println!("--shard {text}: {e}");
        assert!(e.contains(needle) && e.contains(text), "{text}: {e}");
    }
    // SLURM: index relative to the array's minimum; count from the environment or given
    let env = |pairs: &'static [(&'static str, &'static str)]| {
        move |k: &str| {
            pairs
                .iter()
                .find(|(n, _)| *n == k)
                .map(|(_, v)| v.to_string())
        }
    };
    assert_eq!(Shard::from_slurm(env(&[]), None).expect("unset"), None);
    let s = Shard::from_slurm(
        env(&[
            ("SLURM_ARRAY_TASK_ID", "5"),
            ("SLURM_ARRAY_TASK_MIN", "4"),
            ("SLURM_ARRAY_TASK_COUNT", "3"),
        ]),
        None,
    )
    .expect("valid");
    assert_eq!(s, Some(Shard { index: 1, count: 3 }));
    let e = Shard::from_slurm(env(&[("SLURM_ARRAY_TASK_ID", "1")]), None)
        .expect_err("no count")
        .to_string();
    assert!(e.contains("--shard-count"), "{e}");
    assert_eq!(
        Shard::from_slurm(env(&[("SLURM_ARRAY_TASK_ID", "1")]), Some(2)).expect("given"),
        Some(Shard { index: 1, count: 2 })
    );
    assert!(Shard::from_slurm(env(&[("SLURM_ARRAY_TASK_ID", "2")]), Some(2)).is_err());
}

#[test]
fn manifest_round_trips_through_json_and_rejects_other_formats() {
    let m = paper_manifest();
    let path = Path::new("sweep.json");
    let back = Manifest::from_json(&m.to_json().expect("serialises"), path).expect("parses");
    assert_eq!(back, m);
    assert_eq!(
        back.point_scene(&back.points[3]).expect("scene").pair.y0,
        m.points[3].y0
    );
    let other = m
        .to_json()
        .expect("serialises")
        .replace(MANIFEST_FORMAT, "vesipair-sweep/0");
    let e = Manifest::from_json(&other, path)
        .expect_err("format")
        .to_string();
    assert!(e.contains("vesipair-sweep/0"), "{e}");
    assert!(Manifest::from_json("{", path).is_err());
}

#[test]
fn bad_lattice_options_are_clear_errors() {
    let e = parse_spacing("A=0.3").map(|s| {
        let sc = scene();
        let mut spec = LatticeSpec::paper(vec![Region::A], &sc);
        spec.spacing = s;
        spec.validate()
    });
    let e = e
        .expect("parses")
        .expect_err("0.3 does not divide 2")
        .to_string();
    println!("{e}");
    assert!(e.contains("spacing A") && e.contains("divisor of 2"), "{e}");
    assert!(parse_spacing("A:1")
        .expect_err("no =")
        .to_string()
        .contains("no `=`"));
    assert!(parse_regions("A,D")
        .expect_err("D")
        .to_string()
        .contains("`D`"));
    assert!(parse_list("10,x")
        .expect_err("x")
        .to_string()
        .contains("`x`"));
    assert_eq!(
        parse_regions("B, a").expect("ok"),
        vec![Region::A, Region::B]
    );
}

#[test]
fn an_existing_manifest_is_reused_only_with_the_same_parameters() {
    let dir = std::env::temp_dir().join(format!("vesipair-sweep-unit-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    let request = SpecRequest {
        regions: Some(vec![Region::A]),
        spacing: Some([(Region::A, 1.0)].into_iter().collect()),
        ..Default::default()
    };
    let level2 =
        Scene::from_toml_str(Scene::DEFAULT_TOML, &["vesicle.mesh_level=2".into()]).expect("scene");
    let (m, created) = open_or_create(&dir, &request, Some(&level2)).expect("created");
    assert!(created && dir.join(MANIFEST_FILE).exists() && dir.join(SCENE_FILE).exists());
    // the same request, or none at all, reuses it
    let (again, created) = open_or_create(&dir, &request, Some(&level2)).expect("same");
    assert!(!created && again == m);
    let (again, _) = open_or_create(&dir, &SpecRequest::default(), None).expect("bare");
    assert_eq!(again, m);
    // another spacing or scene is refused, naming the difference
    let other = SpecRequest {
        spacing: Some([(Region::A, 0.5)].into_iter().collect()),
        ..Default::default()
    };
    let e = open_or_create(&dir, &other, None)
        .expect_err("spacing")
        .to_string();
    println!("{e}");
    assert!(e.contains("spacing A: given 0.5, manifest 1"), "{e}");
    let e = open_or_create(&dir, &SpecRequest::default(), Some(&scene()))
        .expect_err("scene")
        .to_string();
    println!("{e}");
    assert!(e.contains("vesicle.mesh_level = 3 (manifest: 2)"), "{e}");
    let e = Manifest::load(&dir.join("nowhere"))
        .expect_err("none")
        .to_string();
    assert!(e.contains("no sweep manifest"), "{e}");
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn actions_follow_the_state_of_each_log() {
    assert_eq!(action(&PointState::Complete, true), Action::Skip);
    assert_eq!(action(&PointState::Missing, false), Action::Run);
    assert_eq!(
        action(&PointState::Unreadable("x".into()), false),
        Action::Run
    );
    assert_eq!(action(&PointState::Interrupted, false), Action::Resume);
    assert_eq!(
        action(&PointState::Failed("x".into()), false),
        Action::LeaveFailed
    );
    assert_eq!(action(&PointState::Failed("x".into()), true), Action::Run);
}

#[test]
fn a_sweep_thins_the_recording_unless_the_scene_gives_it() {
    let checkpoint = scene().record.checkpoint_every;
    let thinned = base_scene(None, &[]).expect("default base scene");
    assert_eq!(thinned.record.every, checkpoint);
    assert_eq!(thinned.record.viz_every, checkpoint);
    // a --set keeps its value; the other key is still thinned
    let set = base_scene(None, &["record.every=1".to_string()]).expect("with --set");
    assert_eq!((set.record.every, set.record.viz_every), (1, checkpoint));
    // so does a key the scene file gives
    let path = std::env::temp_dir().join(format!("vesipair-thin-{}.toml", std::process::id()));
    std::fs::write(&path, "[record]\nviz_every = 7\ncheckpoint_every = 50\n").expect("write");
    let file = base_scene(Some(&path), &[]).expect("from file");
    let _ = std::fs::remove_file(&path);
    assert_eq!((file.record.every, file.record.viz_every), (50, 7));
    // a key named only in a comment or another table is not given
    assert!(!crate::config::key_is_given(
        "record.every",
        Some("# record.every = 3\n[time]\nevery = 2\n"),
        &[]
    ));
}
