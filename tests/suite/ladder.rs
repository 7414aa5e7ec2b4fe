//! `sao::LADDER` is tied to the committed sweep (docs/sweep/sweep.json): each
//! rung's RMSE is the mean over the sweep's scenes of its RMSE against the
//! ray-traced truth, and the rungs are ordered from least to most accurate,
//! so the budget controller climbs toward pictures closer to the truth.
//! Regenerating the sweep with other figures fails this test until the
//! ladder is updated (the failure prints the recomputed values).

use sao::{LADDER, Resolution};
use serde_json::Value;

fn resolution(v: &Value) -> Option<Resolution> {
    match v.as_str()? {
        "Full" => Some(Resolution::Full),
        "Half" => Some(Resolution::Half),
        "Quarter" => Some(Resolution::Quarter),
        _ => None,
    }
}

#[test]
fn the_ladder_matches_the_committed_sweep_against_the_truth() {
    let path = concat!(env!("CARGO_MANIFEST_DIR"), "/docs/sweep/sweep.json");
    let text = std::fs::read_to_string(path).expect("docs/sweep/sweep.json is committed");
    let report: Value = serde_json::from_str(&text).expect("valid JSON");
    let defaults = sao::SaoSettings::default();
    let scenes: Vec<&str> = report["config"]["scenes"]
        .as_array()
        .expect("scenes")
        .iter()
        .filter_map(Value::as_str)
        .collect();
    assert!(
        scenes.len() >= 5,
        "the sweep covers {} scenes",
        scenes.len()
    );
    let mut recomputed = Vec::new();
    for rung in LADDER {
        let mut errors = Vec::new();
        for scene in &scenes {
            let found = report["cases"].as_array().expect("cases").iter().find(|c| {
                let k = &c["case"];
                k["group"] == "frontier"
                    && k["scene"] == *scene
                    && c["error"].is_null()
                    && k["samples"] == rung.samples
                    && k["blur"] == rung.blur
                    && resolution(&k["resolution"]) == Some(rung.resolution)
                    && k["blur_radius"] == defaults.blur_radius
                    && k["blur_stride"] == defaults.blur_stride
                    && k["authors"] == false
            });
            let rmse = found
                .and_then(|c| c["accuracy"]["rmse"].as_f64())
                .unwrap_or_else(|| panic!("{rung:?} not measured on {scene}"));
            errors.push(rmse);
        }
        let mean = errors.iter().sum::<f64>() / errors.len() as f64;
        recomputed.push((rung, mean));
    }
    let listing: String = recomputed
        .iter()
        .map(|(r, m)| {
            format!(
                "rung(Resolution::{:?}, {}, {}, {:.4}),\n",
                r.resolution, r.samples, r.blur, m
            )
        })
        .collect();
    for (rung, mean) in &recomputed {
        assert!(
            (f64::from(rung.rmse) - mean).abs() <= 5e-4,
            "{rung:?}: the sweep gives {mean:.4}. Recomputed ladder:\n{listing}"
        );
    }
    for pair in recomputed.windows(2) {
        assert!(
            pair[1].1 < pair[0].1,
            "the ladder is not ordered by truth RMSE: {:?} then {:?}\n{listing}",
            pair[0],
            pair[1]
        );
    }
}
