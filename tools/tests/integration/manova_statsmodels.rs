//! Cross-checks `softmesh stats manova` against statsmodels' MANOVA on a
//! seeded synthetic data set (3 shapes × 15 grasps, 6 features).
//!
//! FAILS (does not skip) when python3 or statsmodels is missing: install with
//! `pip install statsmodels` (pinned in tests/requirements.txt).

use std::path::PathBuf;
use std::process::Command;

use crate::synthetic_features::{
    describe, softmesh, stdout_json, synthetic_grasps, temp_file, to_csv,
};

const STATISTICS: [&str; 4] = [
    "wilks_lambda",
    "pillai_trace",
    "hotelling_lawley_trace",
    "roy_greatest_root",
];
const RELATIVE_FIELDS: [&str; 4] = ["value", "num_df", "den_df", "f_value"];

fn workspace_root() -> PathBuf {
    PathBuf::from(concat!(env!("CARGO_MANIFEST_DIR"), "/.."))
}

fn statsmodels_manova(file: &str) -> serde_json::Value {
    let out = Command::new(softmesh_tests::python::python3())
        .arg("tests/reference/manova_statsmodels.py")
        .arg(file)
        .current_dir(workspace_root())
        .output()
        .unwrap_or_else(|e| {
            panic!("could not run python3: {e}; install Python 3 and `pip install statsmodels`")
        });
    assert!(
        out.status.success(),
        "the statsmodels reference failed (is it installed? `pip install statsmodels`, \
         pinned in tests/requirements.txt)\n{}",
        describe(&out)
    );
    serde_json::from_slice(&out.stdout)
        .unwrap_or_else(|e| panic!("reference printed no JSON: {e}\n{}", describe(&out)))
}

fn number(json: &serde_json::Value, statistic: &str, field: &str) -> f64 {
    json["tests"][statistic][field]
        .as_f64()
        .or_else(|| json[statistic][field].as_f64())
        .unwrap_or_else(|| panic!("{statistic}.{field} missing in {json}"))
}

#[test]
fn manova_agrees_with_statsmodels() {
    // A separation giving p-values of order 1e-3..1e-1, where both the
    // statistic and the tail probability matter.
    let samples = synthetic_grasps(20_240_611, 15, 0.6);
    let path = temp_file("manova.csv", &to_csv(&samples));
    let file = path.to_str().expect("utf-8 temp path");

    let ours = stdout_json(&softmesh(&["stats", "manova", file, "--json"]));
    let reference = statsmodels_manova(file);
    println!("softmesh:\n{ours:#}\nstatsmodels:\n{reference:#}");

    assert_eq!(ours["samples"], 45);
    assert_eq!(ours["eigenvalues"].as_array().map(Vec::len), Some(2));
    for statistic in STATISTICS {
        for field in RELATIVE_FIELDS {
            let (a, b) = (
                number(&ours, statistic, field),
                number(&reference, statistic, field),
            );
            assert!(
                (a - b).abs() <= 1e-6 * b.abs(),
                "{statistic}.{field}: softmesh {a}, statsmodels {b}"
            );
        }
        let (a, b) = (
            number(&ours, statistic, "p_value"),
            number(&reference, statistic, "p_value"),
        );
        // 1e-6 absolute as required; also 1e-6 relative, which the two
        // implementations meet by orders of magnitude.
        assert!(
            (a - b).abs() <= 1e-6 && (a - b).abs() <= 1e-6 * b,
            "{statistic}.p_value: softmesh {a}, statsmodels {b}"
        );
    }
    let _ = std::fs::remove_file(path);
}

#[test]
fn manova_table_and_bad_input() {
    let samples = synthetic_grasps(5, 10, 3.0);
    let path = temp_file("manova-table.csv", &to_csv(&samples));
    let out = softmesh(&[
        "stats",
        "manova",
        path.to_str().unwrap(),
        "--group-column",
        "label",
    ]);
    assert!(out.status.success(), "{}", describe(&out));
    let text = String::from_utf8_lossy(&out.stdout);
    for row in [
        "Wilks' lambda",
        "Pillai's trace",
        "Hotelling-Lawley trace",
        "Roy's greatest root",
        "Pr > F",
    ] {
        assert!(text.contains(row), "missing {row:?} in\n{text}");
    }

    // Two identical columns: W is singular.
    let singular = "x,y,label\n1,1,a\n2,2,a\n3,3,a\n4,4,b\n6,6,b\n5,5,b\n";
    let path = temp_file("manova-singular.csv", singular);
    let out = softmesh(&["stats", "manova", path.to_str().unwrap()]);
    assert_eq!(out.status.code(), Some(2), "{}", describe(&out));
    assert!(
        String::from_utf8_lossy(&out.stderr).contains("singular"),
        "{}",
        describe(&out)
    );
}
