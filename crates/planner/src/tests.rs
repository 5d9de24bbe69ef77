use super::*;
use lightprop_ablation::Results;
use std::path::PathBuf;

fn root() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../..")
}

fn committed() -> Results {
    Results::read(&root().join("docs/ablations/planner"))
        .expect("docs/ablations/planner/results.json reads")
        .expect("docs/ablations/planner/results.json is committed")
}

fn scene(text: &str) -> Scene {
    Scene::parse(text, "<test scene>", Path::new(".")).expect("test scene parses")
}

/// A box of medium with extinction `sigma` and albedo `albedo`, lit by `light`, with `meshes`.
fn procedural(sigma: f32, albedo: f32, light: &str, meshes: &str) -> Scene {
    scene(&format!(
        r#"Scene(
        camera: Perspective(eye: (0.0, 0.5, 3.0), target: (0.0, 0.5, 0.0), up: (0.0, 1.0, 0.0), fov_y_deg: 40.0),
        lights: [{light}],
        volumes: [Volume(
            bounds: (min: (-0.5, 0.0, -0.5), max: (0.5, 1.0, 0.5)),
            data: Procedural((kind: Box(min: (0.1, 0.1, 0.1), max: (0.9, 0.9, 0.9)), resolution: (16, 16, 16))),
            transfer: (extinction: [(0.0, 0.0), (1.0, 1.0)], albedo: [(0.0, ({albedo}, {albedo}, {albedo}))], density_scale: {sigma}),
        )],
        meshes: [{meshes}],
    )"#
    ))
}

const SUN: &str = "Directional(direction: (0.3, -1.0, -0.2), irradiance: (3.0, 3.0, 3.0))";
const POINT: &str = "Point(position: (0.0, 3.0, 1.0), intensity: (10.0, 10.0, 10.0))";
const AREA: &str = "RectArea(center: (0.0, 2.5, 0.5), direction: (0.0, -1.0, -0.2), size: (1.0, 1.0), radiance: (4.0, 4.0, 4.0))";
const CUBE: &str = "Mesh(source: Box(size: (0.3, 0.3, 0.3)), transform: (translate: (0.0, 0.2, 0.0)), material: (albedo: (0.8, 0.8, 0.8)))";

fn planned(s: &Scene, request: &Request) -> Plan {
    let medium = Medium::from_scene(s).expect("medium");
    let features = Features::of(s, &medium, request.size);
    plan(s, &features, &embedded_model(), &embedded_gains(), request).expect("plans")
}

#[test]
fn the_embedded_gains_are_the_fit_of_the_committed_suite() {
    let fitted = fit_suite(&root().join("docs/accuracy"), "docs/accuracy")
        .expect("the suite reads and fits");
    let fitted = Gains::parse(&fitted.to_json(), "the fit").expect("the fit's JSON reads");
    assert_eq!(
        fitted,
        embedded_gains(),
        "crates/planner/src/gains.json is stale: regenerate it with `lightprop plan --fit-gains docs/accuracy -o crates/planner/src/gains.json --force`"
    );
}

/// Gains whose multiple-scattering and soft-shadow ratios are constants.
fn gains_with(multiple: f64, soft: f64) -> Gains {
    let mut g = embedded_gains();
    g.single_gap.slope = 0.0;
    g.single_gap.meshes = 0.0;
    g.single_gap.intercept = 2f64.ln();
    for (fit, ratio) in [(&mut g.multiple, multiple), (&mut g.soft, soft)] {
        fit.intercept = ratio.ln();
        fit.slope = 0.0;
        fit.meshes = 0.0;
        fit.time_ratio = 3.0;
    }
    g
}

fn planned_with(s: &Scene, gains: &Gains, error_budget: f64) -> Plan {
    let medium = Medium::from_scene(s).expect("medium");
    let request = Request {
        error_budget: Some(error_budget),
        ..Request::new((64, 64))
    };
    let features = Features::of(s, &medium, request.size);
    plan(s, &features, &embedded_model(), gains, &request).expect("plans")
}

#[test]
fn auto_turns_a_feature_on_only_where_it_pays_under_the_budget() {
    let thick = procedural(10.0, 0.9, SUN, "");
    // Half the error for 3x the time: taken where single scattering cannot meet the budget,
    // not where it can (it is cheaper).
    let p = planned_with(&thick, &gains_with(0.5, 1.0), 1e-4);
    assert_eq!(p.pipeline, "volume_multiple.ron", "{}", p.table());
    let p = planned_with(&thick, &gains_with(0.5, 1.0), 0.9);
    assert_eq!(p.pipeline, "volume_hard.ron", "{}", p.table());
    // No gain: never worth its time.
    let p = planned_with(&thick, &gains_with(1.0, 1.0), 1e-4);
    assert_eq!(p.pipeline, "volume_hard.ron", "{}", p.table());
    // Single scattering's predicted FLIP carries the single gap against full transport.
    let c = p
        .candidates
        .iter()
        .find(|c| !c.multiple && c.config == p.config)
        .expect("the single candidate");
    let base = embedded_model()
        .predict_flip(&p.features, &p.config)
        .expect("predicted");
    assert!((c.predicted_flip / base - 2.0).abs() < 1e-9, "{c:?}");

    let lit = procedural(1.0, 0.1, AREA, CUBE);
    let p = planned_with(&lit, &gains_with(1.0, 0.5), 1e-4);
    assert_eq!(p.pipeline, "mixed_soft.ron", "{}", p.table());
    let p = planned_with(&lit, &gains_with(1.0, 1.0), 1e-4);
    assert_eq!(p.pipeline, "mixed_hard.ron", "{}", p.table());
    let p = planned_with(&lit, &gains_with(1.0, 0.5), 0.9);
    assert_eq!(p.pipeline, "mixed_hard.ron", "{}", p.table());
}

#[test]
fn the_embedded_model_is_the_fit_of_the_committed_sweep() {
    let results = committed();
    let features = sweep_features(&results, &root()).expect("the sweep's scenes load");
    let fitted = fit(&results, &features, "docs/ablations/planner", &[]).expect("fits");
    // Through the file's text, as the embedded model is read.
    let fitted = Model::parse(&fitted.to_json(), "the fit").expect("the fit's JSON reads");
    assert_eq!(
        fitted,
        embedded_model(),
        "crates/planner/src/model.json is stale: regenerate it with `lightprop plan --fit docs/ablations/planner -o crates/planner/src/model.json --force`"
    );
}

#[test]
fn a_volume_only_scene_gets_no_polygon_passes_and_no_supersampling() {
    let p = planned(&procedural(2.0, 0.5, SUN, ""), &Request::new((128, 128)));
    assert!(p.pipeline.starts_with("volume_"), "{}", p.pipeline);
    assert!(!p.text.contains("PolygonPrepass"));
    assert_eq!(p.config.eye_scale, 1.0);
    assert!(
        p.candidates
            .iter()
            .filter(|c| c.config.eye_scale != 1.0)
            .all(|c| c.pruned.is_some())
    );
    assert!(p.candidates.iter().any(|c| c.pruned.is_none()));
}

#[test]
fn low_albedo_times_depth_gets_single_scattering_and_high_gets_multiple() {
    // albedo 0.1 x extinction 1 x depth about 0.8: 0.08, under the threshold.
    let thin = planned(&procedural(1.0, 0.1, SUN, ""), &Request::new((64, 64)));
    assert!(thin.features.scattering_depth() < MULTIPLE_SCATTERING_MIN_DEPTH);
    assert_eq!(thin.pipeline, "volume_hard.ron");
    // albedo 0.9 x extinction 10 x 0.8: 7.
    assert!(thin.candidates.iter().all(|c| !c.multiple));
    // Above it, both are weighed (the budget chooses; see the test below).
    let thick = planned(&procedural(10.0, 0.9, SUN, ""), &Request::new((64, 64)));
    assert!(thick.features.scattering_depth() > MULTIPLE_SCATTERING_MIN_DEPTH);
    for m in [false, true] {
        assert!(
            thick
                .candidates
                .iter()
                .any(|c| c.multiple == m && c.pruned.is_none())
        );
    }
    let why = &thick
        .decisions
        .iter()
        .find(|d| d.what == "scattering")
        .expect("a scattering decision")
        .why;
    assert!(why.contains("leave-one-out"), "{why}");
    // Asking for single scattering keeps it.
    let asked = planned(
        &procedural(10.0, 0.9, SUN, ""),
        &Request {
            scattering: Scattering::Single,
            ..Request::new((64, 64))
        },
    );
    assert_eq!(asked.pipeline, "volume_hard.ron");
}

#[test]
fn point_and_directional_lights_get_hard_shadows() {
    for light in [POINT, SUN] {
        let p = planned(&procedural(1.0, 0.1, light, CUBE), &Request::new((64, 64)));
        assert_eq!(p.pipeline, "mixed_hard.ron", "{light}");
        let shadows = p
            .decisions
            .iter()
            .find(|d| d.what == "shadows")
            .expect("a shadows decision");
        assert_eq!(shadows.choice, "hard");
        assert!(shadows.why.contains("without extent"), "{}", shadows.why);
    }
}

#[test]
fn an_area_light_with_meshes_weighs_soft_shadows() {
    let s = procedural(1.0, 0.1, AREA, CUBE);
    let p = planned(&s, &Request::new((64, 64)));
    assert!(p.features.largest_light_deg() >= SOFT_SHADOW_MIN_DEG);
    for soft in [false, true] {
        assert!(
            p.candidates
                .iter()
                .any(|c| c.soft == soft && c.pruned.is_none())
        );
    }
    assert_eq!(p.text.contains("SoftShadows"), p.soft);
    assert_eq!(
        p.pipeline,
        if p.soft {
            "mixed_soft.ron"
        } else {
            "mixed_hard.ron"
        }
    );
    // Soft shadows when asked.
    let soft = planned(
        &s,
        &Request {
            shadows: Shadows::Soft,
            ..Request::new((64, 64))
        },
    );
    assert_eq!(soft.pipeline, "mixed_soft.ron");
    assert!(soft.text.contains("SoftShadows"));
    // Meshes: supersampling stays a candidate.
    assert!(
        p.candidates
            .iter()
            .any(|c| c.config.eye_scale > 1.0 && c.pruned.is_none())
    );
    // Hard shadows when asked.
    let hard = planned(
        &s,
        &Request {
            shadows: Shadows::Hard,
            ..Request::new((64, 64))
        },
    );
    assert_eq!(hard.pipeline, "mixed_hard.ron");
}

#[test]
fn the_pipeline_text_carries_the_chosen_parameters() {
    let s = procedural(1.0, 0.1, SUN, CUBE);
    let config = Config {
        spacing: 2.0,
        light_scale: 0.5,
        eye_scale: 2.0,
    };
    let text = pipeline_text("mixed_hard.ron", &config, &s, &embedded_model()).expect("text");
    let p = PipelineFile::parse("planned", &text).expect("parses");
    assert_eq!(p.spec.buffers["light"].scale, Some(0.5));
    assert_eq!(p.spec.buffers["eye"].scale, Some(2.0));
    assert!(
        text.contains("SlicePlanner(spacing: VoxelSpacing(2.0))"),
        "{text}"
    );
}

fn candidate(ms: f64, flip: f64) -> Candidate {
    Candidate {
        config: Config {
            spacing: ms,
            light_scale: 1.0,
            eye_scale: 1.0,
        },
        multiple: false,
        soft: false,
        predicted_ms: ms,
        predicted_flip: flip,
        pruned: None,
    }
}

#[test]
fn choose_takes_the_cheapest_within_the_error_budget_or_the_best_within_time() {
    let c = [
        candidate(10.0, 0.05),
        candidate(20.0, 0.03),
        candidate(40.0, 0.02),
        Candidate {
            pruned: Some("no".into()),
            ..candidate(5.0, 0.001)
        },
        // Within FLIP_TIE of index 2's FLIP, and faster.
        candidate(30.0, 0.021),
    ];
    let with = |e: Option<f64>, t: Option<f64>| {
        choose(
            &c,
            &Request {
                error_budget: e,
                time_budget: t,
                ..Request::new((64, 64))
            },
        )
        .expect("a choice")
        .0
    };
    assert_eq!(with(Some(0.04), None), 1);
    assert_eq!(with(Some(0.06), None), 0);
    // Nothing within: the least FLIP, tied to the faster 4 (the pruned one never).
    assert_eq!(with(Some(0.01), None), 4);
    assert_eq!(with(None, Some(25.0)), 1);
    assert_eq!(with(None, Some(50.0)), 4);
    // Nothing within the time budget: the fastest.
    assert_eq!(with(None, Some(1.0)), 0);
    assert_eq!(with(Some(0.025), Some(30.0)), 4);
    // Both budgets, nothing meets both: the least FLIP within the time budget.
    assert_eq!(with(Some(0.025), Some(25.0)), 1);
    // The default error budget is 0.02.
    assert_eq!(with(None, None), 2);
}

/// The measured time of `chosen` over the least measured time of the rows in `own` (one
/// scene's) with FLIP at most its FLIP: 1 on the Pareto front.
fn pareto_ratio(own: &[&Sample], chosen: &Sample) -> (f64, f64) {
    let pareto = own
        .iter()
        .filter(|r| r.flip <= chosen.flip)
        .map(|r| r.frame_ms)
        .fold(f64::INFINITY, f64::min);
    (chosen.frame_ms / pareto, pareto)
}

/// The acceptance test of the planner (issue 14): for each scene of the committed sweep, fit
/// the model from the other scenes' rows only, plan the scene under several error and time
/// budgets, and look up the chosen configuration's measured time and FLIP: its time must be
/// within 10% of the least measured time of that scene's configurations with FLIP at most the
/// chosen one's. The check itself discriminates: in every scene some measured configurations
/// fail it.
#[test]
fn leave_one_out_choices_are_within_ten_percent_of_the_pareto_time() {
    let results = committed();
    let features = sweep_features(&results, &root()).expect("the sweep's scenes load");
    let samples = Sample::all(&results).expect("rows read");
    let scenes: Vec<&String> = features.keys().collect();
    assert_eq!(scenes.len(), 5, "the planner's sweep has five scenes");
    let mut report = String::new();
    let mut failures = Vec::new();
    for scene_name in &scenes {
        let model = fit(&results, &features, "leave-one-out", &[scene_name.as_str()])
            .expect("fits without the scene");
        assert!(
            model.error.iter().all(|e| !e.scenes.contains(scene_name)),
            "the left-out scene is not in its own model"
        );
        let f = &features[*scene_name];
        let s = Scene::load(&root().join("sweeps").join(scene_name.as_str())).expect("scene loads");
        let family = model::base_family(f.has_meshes());
        let own: Vec<&Sample> = samples.iter().filter(|r| &r.scene == *scene_name).collect();
        let off_front = own
            .iter()
            .filter(|r| r.family == family && pareto_ratio(&own, r).0 > 1.1)
            .count();
        assert!(
            off_front > 0,
            "{scene_name}: every configuration is within 10% of the front, so the check cannot fail"
        );
        report.push_str(&format!(
            "{scene_name}: {off_front} of {} {family} configurations are over 1.1 x the Pareto time\n",
            own.iter().filter(|r| r.family == family).count()
        ));
        let budgets = [0.003, 0.005, 0.0075, 0.01, 0.015, 0.02, 0.03, 0.05]
            .map(|e| (Some(e), None))
            .into_iter()
            .chain([60.0, 120.0, 250.0, 500.0, 1000.0].map(|t| (None, Some(t))));
        for (error_budget, time_budget) in budgets {
            let request = Request {
                error_budget,
                time_budget,
                scattering: Scattering::Single,
                shadows: Shadows::Hard,
                ..Request::new(results.settings.size)
            };
            let p = plan(&s, f, &model, &embedded_gains(), &request).expect("plans");
            assert_eq!(p.pipeline, format!("{family}.ron"));
            let chosen = own
                .iter()
                .find(|r| r.family == family && r.config == p.config)
                .expect("the chosen configuration was measured");
            let (ratio, pareto) = pareto_ratio(&own, chosen);
            let budget = match (error_budget, time_budget) {
                (Some(e), _) => format!("FLIP <= {e}"),
                (_, Some(t)) => format!("ms <= {t}"),
                _ => unreachable!(),
            };
            let line = format!(
                "{scene_name} {budget}: {} spacing {} light {} eye {}: {:.1} ms FLIP {:.4}; Pareto {:.1} ms; ratio {ratio:.3}",
                p.pipeline,
                p.config.spacing,
                p.config.light_scale,
                p.config.eye_scale,
                chosen.frame_ms,
                chosen.flip,
                pareto
            );
            report.push_str(&line);
            report.push('\n');
            if ratio > 1.1 {
                failures.push(line);
            }
        }
    }
    println!("{report}");
    assert!(
        failures.is_empty(),
        "over 1.1 x the Pareto time:\n{}",
        failures.join("\n")
    );
}
