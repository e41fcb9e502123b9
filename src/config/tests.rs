use super::*;

fn set(items: &[&str]) -> Vec<String> {
    items.iter().map(|s| s.to_string()).collect()
}

fn err_with(items: &[&str]) -> String {
    Scene::from_toml_str("", &set(items))
        .expect_err("should be rejected")
        .to_string()
}

fn assert_invalid(items: &[&str], field: &str, value: &str) {
    let err = Scene::from_toml_str("", &set(items)).expect_err("should be rejected");
    assert!(
        matches!(&err, SceneError::Invalid { field: f, value: v, .. } if f == field && v == value),
        "{items:?}: unexpected error {err:?}"
    );
    let msg = err.to_string();
    assert!(msg.contains(field) && msg.contains(value), "{msg}");
}

#[test]
fn default_file_parses_and_equals_default() {
    let parsed = Scene::from_toml_str(Scene::DEFAULT_TOML, &[]).unwrap();
    assert_eq!(parsed, Scene::default());
    assert_eq!(parsed, Scene::default_scene());
    assert_eq!(Scene::from_toml_str("", &[]).unwrap(), Scene::default());
    Scene::default().validate().unwrap();
}

#[test]
fn default_file_mentions_every_key() {
    let schema = schema();
    let doc: toml::Table = Scene::DEFAULT_TOML.parse().unwrap();
    for (table, keys) in &schema {
        if table == "vesicle1" || table == "vesicle2" {
            continue;
        }
        if table == "wall" {
            // optional: commented out in the default file, every key shown
            assert!(Scene::DEFAULT_TOML.contains("\n# [wall]\n"));
            for key in keys.as_table().unwrap().keys() {
                assert!(
                    Scene::DEFAULT_TOML.contains(&format!("\n# {key} = ")),
                    "wall.{key}"
                );
            }
            continue;
        }
        for key in keys.as_table().unwrap().keys() {
            assert!(
                doc[table].as_table().unwrap().contains_key(key),
                "{table}.{key}"
            );
        }
    }
}

#[test]
fn toml_round_trip() {
    let s = Scene::from_toml_str(
        "",
        &set(&["vesicle2.radius=1.1", "solver.bending_scheme=julicher"]),
    )
    .unwrap();
    let back = Scene::from_toml_str(&s.to_toml_string(), &[]).unwrap();
    assert_eq!(back, s);
}

#[test]
fn overrides_apply() {
    let s = Scene::from_toml_str(
        Scene::DEFAULT_TOML,
        &set(&[
            "flow.capillary=10",
            "vesicle.mesh_level=4",
            "pair.y0=1",
            "pair.x0 = -12.5",
            "vesicle2.radius=1.1",
            "solver.bending_scheme=julicher",
            "solver.threads=2",
            "time.dt=2e-4",
        ]),
    )
    .unwrap();
    assert_eq!(s.flow.capillary, 10.0);
    assert_eq!(s.vesicle.mesh_level, 4);
    assert_eq!(s.pair.y0, 1.0);
    assert_eq!(s.pair.x0, -12.5);
    assert_eq!(s.vesicle2.radius, Some(1.1));
    assert_eq!(s.vesicle1, VesicleOverride::default());
    assert_eq!(s.solver.bending_scheme, BendingSchemeName::Julicher);
    assert_eq!(s.solver.threads, 2);
    assert_eq!(s.time.dt, 2e-4);
    // Quoted strings work too; later overrides win.
    let s = Scene::from_toml_str(
        "",
        &set(&[
            "solver.bending_scheme=\"julicher\"",
            "flow.capillary=1",
            "flow.capillary=2",
        ]),
    )
    .unwrap();
    assert_eq!(s.solver.bending_scheme, BendingSchemeName::Julicher);
    assert_eq!(s.flow.capillary, 2.0);
}

#[test]
fn integers_accepted_for_floats_in_file() {
    let s = Scene::from_toml_str("[flow]\ncapillary = 10\n[pair]\ny0 = 1\n", &[]).unwrap();
    assert_eq!(s.flow.capillary, 10.0);
    assert_eq!(s.pair.y0, 1.0);
}

#[test]
fn vesicle_overrides_resolve() {
    let s = Scene::from_toml_str(
        "[vesicle]\nreduced_volume = 0.9\n[vesicle2]\nradius = 1.2\nmesh_level = 4\n",
        &set(&["vesicle1.reduced_volume=0.8"]),
    )
    .unwrap();
    let v1 = s.vesicle(0);
    let v2 = s.vesicle(1);
    assert_eq!(
        v1,
        VesicleParams {
            reduced_volume: 0.8,
            radius: 1.0,
            mesh_level: 3
        }
    );
    assert_eq!(
        v2,
        VesicleParams {
            reduced_volume: 0.9,
            radius: 1.2,
            mesh_level: 4
        }
    );
}

#[test]
fn invalid_values_name_field_and_value() {
    assert_invalid(&["vesicle.reduced_volume=0"], "vesicle.reduced_volume", "0");
    assert_invalid(
        &["vesicle.reduced_volume=1.2"],
        "vesicle.reduced_volume",
        "1.2",
    );
    assert_invalid(
        &["vesicle2.reduced_volume=-0.5"],
        "vesicle2.reduced_volume",
        "-0.5",
    );
    assert_invalid(&["flow.capillary=-1"], "flow.capillary", "-1");
    assert_invalid(&["flow.capillary=inf"], "flow.capillary", "inf");
    assert_invalid(&["flow.capillary=nan"], "flow.capillary", "NaN");
    assert_invalid(&["flow.viscosity_ratio=2"], "flow.viscosity_ratio", "2");
    assert_invalid(&["time.dt=0"], "time.dt", "0");
    assert_invalid(&["time.dt=-1e-3"], "time.dt", "-0.001");
    assert_invalid(&["time.dt=nan"], "time.dt", "NaN");
    assert_invalid(&["time.contact_dt=-1e-4"], "time.contact_dt", "-0.0001");
    assert_invalid(
        &["solver.contact_distance=1.5"],
        "solver.contact_distance",
        "1.5",
    );
    assert_invalid(
        &["solver.implicit_tolerance=0"],
        "solver.implicit_tolerance",
        "0",
    );
    assert_invalid(
        &["solver.implicit_max_iterations=0"],
        "solver.implicit_max_iterations",
        "0",
    );
    assert_invalid(&["time.max_steps=0"], "time.max_steps", "0");
    assert_invalid(&["vesicle.mesh_level=1"], "vesicle.mesh_level", "1");
    assert_invalid(&["vesicle.mesh_level=6"], "vesicle.mesh_level", "6");
    assert_invalid(&["vesicle1.mesh_level=7"], "vesicle1.mesh_level", "7");
    assert_invalid(&["vesicle.radius=0"], "vesicle.radius", "0");
    assert_invalid(&["vesicle2.radius=-1"], "vesicle2.radius", "-1");
    assert_invalid(&["pair.x_end=-20"], "pair.x_end", "-20");
    assert_invalid(&["pair.x_end=-10"], "pair.x_end", "-10");
    assert_invalid(&["pair.y0=nan"], "pair.y0", "NaN");
    assert_invalid(&["relax.max_strain=0"], "relax.max_strain", "0");
    assert_invalid(&["relax.window_strain=-1"], "relax.window_strain", "-1");
    assert_invalid(&["relax.window_strain=100"], "relax.window_strain", "100");
    assert_invalid(&["relax.angle_tolerance=0"], "relax.angle_tolerance", "0");
    assert_invalid(&["relax.shape_tolerance=-1"], "relax.shape_tolerance", "-1");
    assert_invalid(
        &["relax.initial_inclination=2"],
        "relax.initial_inclination",
        "2",
    );
    assert_invalid(
        &["solver.tension_tolerance=1"],
        "solver.tension_tolerance",
        "1",
    );
    assert_invalid(
        &["solver.tension_tolerance=0"],
        "solver.tension_tolerance",
        "0",
    );
    assert_invalid(
        &["solver.far_tolerance=-1e-5"],
        "solver.far_tolerance",
        "-0.00001",
    );
    assert_invalid(&["solver.far_tolerance=1"], "solver.far_tolerance", "1");
    assert_invalid(
        &["solver.near_subdivision_ratio=0.5"],
        "solver.near_subdivision_ratio",
        "0.5",
    );
    assert_invalid(
        &["solver.near_subdivision_depth=13"],
        "solver.near_subdivision_depth",
        "13",
    );
    assert_invalid(
        &["solver.tension_max_iterations=0"],
        "solver.tension_max_iterations",
        "0",
    );
    assert_invalid(
        &["solver.area_relaxation_time=0"],
        "solver.area_relaxation_time",
        "0",
    );
    assert_invalid(
        &["solver.mesh_regularization=-1"],
        "solver.mesh_regularization",
        "-1",
    );
    assert_invalid(
        &["solver.near_field_edges=-1"],
        "solver.near_field_edges",
        "-1",
    );
    assert_invalid(
        &["solver.quadrature_window=0.5"],
        "solver.quadrature_window",
        "0.5",
    );
    assert_invalid(
        &["solver.preconditioner_refresh=0"],
        "solver.preconditioner_refresh",
        "0",
    );
    assert_invalid(&["pair.refine_levels=3"], "pair.refine_levels", "3");
    assert_invalid(
        &["vesicle.mesh_level=5", "pair.refine_levels=1"],
        "pair.refine_levels",
        "1",
    );
    assert_invalid(&["pair.refine_width=0"], "pair.refine_width", "0");
    assert_invalid(&["guard.max_velocity=0"], "guard.max_velocity", "0");
    assert_invalid(
        &["guard.min_angle_degrees=60"],
        "guard.min_angle_degrees",
        "60",
    );
    assert_invalid(&["guard.min_gap=-0.1"], "guard.min_gap", "-0.1");
    assert_invalid(&["record.every=0"], "record.every", "0");
    assert_invalid(&["record.viz_every=0"], "record.viz_every", "0");
    assert_invalid(
        &["record.checkpoint_every=0"],
        "record.checkpoint_every",
        "0",
    );
    assert_invalid(&["record.flush_seconds=0"], "record.flush_seconds", "0");
    assert_invalid(
        &["record.compression_level=20"],
        "record.compression_level",
        "20",
    );
    // Invalid values in a file are caught too.
    let err = Scene::from_toml_str("[time]\ndt = -1.0\n", &[]).unwrap_err();
    assert!(err.to_string().contains("time.dt"), "{err}");
}

#[test]
fn overlap_rejected() {
    let err = Scene::from_toml_str("", &set(&["pair.x0=-1", "pair.y0=0.5"])).unwrap_err();
    assert!(matches!(err, SceneError::Overlap { .. }), "{err:?}");
    assert!(err.to_string().contains("overlap"));
    // Just beyond the sum of the short semi-axes is accepted (orientation decides).
    let s = Scene::default();
    let (_, short) = s.semi_axes(0);
    let y0 = format!("pair.y0={}", 2.0 * short + 1e-6);
    Scene::from_toml_str("", &set(&["pair.x0=0", &y0])).unwrap();
}

#[test]
fn unknown_keys_rejected() {
    let err = Scene::from_toml_str("[flow]\ncapilary = 3\n", &[]).unwrap_err();
    let msg = err.to_string();
    assert!(msg.contains("flow.capilary"), "{msg}");
    assert!(
        msg.contains("capillary") && msg.contains("viscosity_ratio"),
        "{msg}"
    );

    let err = Scene::from_toml_str("[flw]\ncapillary = 3\n", &[]).unwrap_err();
    assert!(err.to_string().contains("flw"), "{err}");

    let msg = err_with(&["solver.bending=julicher"]);
    assert!(msg.contains("solver.bending"), "{msg}");
    assert!(msg.contains("bending_scheme"), "{msg}");

    let msg = err_with(&["vesicle2.nu=0.9"]);
    assert!(
        msg.contains("vesicle2.nu") && msg.contains("reduced_volume"),
        "{msg}"
    );

    let msg = err_with(&["nosuch.key=1"]);
    assert!(msg.contains("nosuch") && msg.contains("flow"), "{msg}");
}

#[test]
fn bad_overrides_rejected() {
    for items in [
        &["flow.capillary"][..],
        &["flow.capillary="],
        &["=3"],
        &["flow..capillary=3"],
        &["flow=3"],
        &["flow.capillary.x=3"],
    ] {
        let err = Scene::from_toml_str("", &set(items)).unwrap_err();
        assert!(
            matches!(err, SceneError::BadOverride { .. }),
            "{items:?}: {err:?}"
        );
        assert!(err.to_string().contains(items[0]), "{err}");
    }
}

#[test]
fn type_errors_are_parse_errors() {
    let msg = err_with(&["solver.bending_scheme=spline"]);
    assert!(
        msg.contains("spline") && msg.contains("solver.bending_scheme"),
        "{msg}"
    );
    let msg = err_with(&["flow.capillary=fast"]);
    assert!(msg.contains("flow.capillary"), "{msg}");
    let msg = err_with(&["vesicle.mesh_level=3.5"]);
    assert!(msg.contains("vesicle.mesh_level"), "{msg}");
    let err = Scene::from_toml_str("[flow]\ncapillary = \"x\"\n", &[]).unwrap_err();
    assert!(matches!(err, SceneError::Parse { .. }));
    assert!(err.to_string().contains("line 2"), "{err}");
    let err = Scene::from_toml_str("[flow\n", &[]).unwrap_err();
    assert!(err.to_string().contains("line 1"), "{err}");
}

#[test]
fn relax_key_dependencies() {
    let base = Scene::default();
    let key = base.relax_key(0);
    assert_eq!(key.len(), 16);
    assert_eq!(key, Scene::default().relax_key(0));
    assert_eq!(key, base.relax_key(1), "identical vesicles share a key");
    let with = |items: &[&str]| Scene::from_toml_str("", &set(items)).unwrap();
    assert_ne!(with(&["vesicle.reduced_volume=0.9"]).relax_key(0), key);
    assert_ne!(with(&["time.dt=2e-4"]).relax_key(0), key);
    assert_ne!(with(&["flow.capillary=10"]).relax_key(0), key);
    assert_ne!(with(&["solver.bending_scheme=cotangent"]).relax_key(0), key);
    assert_ne!(with(&["solver.kernel_precision=f64"]).relax_key(0), key);
    assert_ne!(with(&["solver.near_subdivision_ratio=4"]).relax_key(0), key);
    assert_ne!(with(&["solver.near_subdivision_depth=8"]).relax_key(0), key);
    // a single membrane has no coupling
    assert_eq!(
        with(&["solver.coupling_points=hat_centroid"]).relax_key(0),
        key
    );
    assert_ne!(with(&["solver.quadrature_window=3"]).relax_key(0), key);
    // the defaults written out keep the key
    assert_eq!(
        with(&[
            "solver.near_subdivision_ratio=2",
            "solver.near_subdivision_depth=5",
            "solver.quadrature_window=0"
        ])
        .relax_key(0),
        key
    );
    // the relaxation has its own integrator (sbdf2 by default): the pair stage's does not
    // enter its key, its own and the implicit solve's tolerance do
    assert_eq!(with(&["time.integrator=euler"]).relax_key(0), key);
    assert_ne!(with(&["relax.integrator=ab2"]).relax_key(0), key);
    assert_ne!(with(&["solver.implicit_tolerance=1e-6"]).relax_key(0), key);
    assert_ne!(with(&["time.tolerance=3e-4"]).relax_key(0), key);
    assert_ne!(
        with(&["solver.mesh_reduced_volume=\"flat\""]).relax_key(0),
        key
    );
    assert_eq!(
        with(&["solver.cross_normal_subtraction=true"]).relax_key(0),
        key
    );
    // the close-passage step does not enter a one-vesicle relaxation
    assert_eq!(with(&["time.contact_dt=1e-4"]).relax_key(0), key);
    assert_ne!(with(&["relax.window_strain=3"]).relax_key(0), key);
    assert_eq!(with(&["pair.y0=1.5"]).relax_key(0), key);
    assert_eq!(with(&["solver.threads=4"]).relax_key(0), key);
    assert_eq!(with(&["time.max_steps=100000"]).relax_key(0), key);
    let s = with(&["vesicle2.radius=1.1"]);
    assert_eq!(s.relax_key(0), key);
    assert_ne!(s.relax_key(1), key);
}

#[test]
fn from_file_reports_path() {
    let missing = Path::new("/nonexistent/scene.toml");
    let err = Scene::from_file(missing, &[]).unwrap_err();
    assert!(matches!(err, SceneError::Read { .. }));
    assert!(err.to_string().contains("/nonexistent/scene.toml"));
    let path = std::env::temp_dir().join(format!("vesipair-scene-{}.toml", std::process::id()));
    std::fs::write(&path, "[pair]\ny0 = 2.0\n").unwrap();
    let s = Scene::from_file(&path, &set(&["flow.capillary=5"])).unwrap();
    std::fs::remove_file(&path).unwrap();
    assert_eq!(s.pair.y0, 2.0);
    assert_eq!(s.flow.capillary, 5.0);
}

#[test]
fn wall_scenes_are_checked_against_the_profile_and_the_vesicles() {
    // the quadratic profile needs a wall and a channel wider than the vesicles
    assert_invalid(&["flow.profile=quadratic"], "flow.profile", "quadratic");
    assert_invalid(&["flow.channel_width=20"], "flow.channel_width", "20");
    assert_invalid(
        &["wall.position=-3", "flow.profile=quadratic"],
        "flow.channel_width",
        "0",
    );
    assert_invalid(
        &[
            "wall.position=-3",
            "flow.profile=quadratic",
            "flow.channel_width=3",
        ],
        "flow.channel_width",
        "3",
    );
    // a wall through a vesicle's centre region, or between the two vesicles
    assert_invalid(&["wall.position=-0.5"], "wall.position", "-0.5");
    assert_invalid(&["wall.position=0", "pair.y0=4"], "wall.position", "0");
    assert_invalid(&["wall.position=inf"], "wall.position", "inf");
    let msg = err_with(&["wall.position=-0.5"]);
    assert!(msg.contains("one side"), "{msg}");
    let s = Scene::from_toml_str(
        "",
        &set(&[
            "wall.position=-3",
            "flow.profile=quadratic",
            "flow.channel_width=20",
        ]),
    )
    .unwrap();
    assert_eq!(Scene::from_toml_str(&s.to_toml_string(), &[]).unwrap(), s);
    assert_eq!(s.relax_key(0), Scene::default().relax_key(0));
}

#[test]
fn free_space_scenes_serialise_without_the_wall_keys() {
    let text = Scene::default().to_toml_string();
    for key in ["wall", "profile", "channel_width"] {
        assert!(!text.contains(key), "{key} in\n{text}");
    }
    let wall = Scene::from_toml_str("", &set(&["wall.position=-3"])).unwrap();
    assert!(wall.to_toml_string().contains("[wall]"));
}
