//! `softmesh classify train|eval` through the binary: seeded separable data,
//! model round trip, confusion matrices, and bad input (exit code 2).

use crate::synthetic_features::{
    describe, softmesh, stdout_json, synthetic_grasps, temp_file, temp_path, to_csv, HEADER,
};

fn confusion_total(evaluation: &serde_json::Value) -> u64 {
    evaluation["confusion"]["counts"]
        .as_array()
        .expect("counts")
        .iter()
        .flat_map(|row| {
            row.as_array()
                .expect("row")
                .iter()
                .map(|c| c.as_u64().expect("count"))
        })
        .sum()
}

#[test]
fn trained_model_scores_at_least_0_9_on_fresh_data() {
    let train = temp_file("train.csv", &to_csv(&synthetic_grasps(1, 20, 6.0)));
    let test = temp_file("test.csv", &to_csv(&synthetic_grasps(2, 15, 6.0)));
    let model = temp_path("knn.json");
    let (train, test, model) = (
        train.to_str().unwrap(),
        test.to_str().unwrap(),
        model.to_str().unwrap(),
    );

    let trained = stdout_json(&softmesh(&[
        "classify", "train", train, "--output", model, "--json",
    ]));
    let ks: Vec<u64> = trained["k_accuracy"]
        .as_array()
        .unwrap()
        .iter()
        .map(|r| r["k"].as_u64().unwrap())
        .collect();
    assert_eq!(ks, vec![1, 3, 5, 7, 9]);
    assert!(
        trained["cross_validation"]["accuracy"].as_f64().unwrap() >= 0.9,
        "{trained:#}"
    );

    let evaluated = stdout_json(&softmesh(&[
        "classify", "eval", test, "--model", model, "--json",
    ]));
    let accuracy = evaluated["accuracy"].as_f64().unwrap();
    assert!(accuracy >= 0.9, "accuracy {accuracy}\n{evaluated:#}");
    assert_eq!(evaluated["k"], trained["best_k"]);
    let (low, high) = (
        evaluated["wilson_95"]["low"].as_f64().unwrap(),
        evaluated["wilson_95"]["high"].as_f64().unwrap(),
    );
    assert!(low < accuracy && accuracy <= high, "{evaluated:#}");
}

#[test]
fn confusion_matrix_counts_sum_to_n() {
    // Overlapping classes so the matrix has off-diagonal entries.
    let data = temp_file("overlap.csv", &to_csv(&synthetic_grasps(3, 15, 1.0)));
    let model = temp_path("overlap-knn.json");
    let (data, model) = (data.to_str().unwrap(), model.to_str().unwrap());

    let trained = stdout_json(&softmesh(&[
        "classify",
        "train",
        data,
        "--output",
        model,
        "--k-candidates",
        "1,3,5",
        "--folds",
        "3",
        "--json",
    ]));
    let cv = &trained["cross_validation"];
    assert_eq!(confusion_total(cv), 45);
    assert_eq!(cv["samples"], 45);
    let best = trained["k_accuracy"]
        .as_array()
        .unwrap()
        .iter()
        .find(|r| r["k"] == trained["best_k"])
        .unwrap();
    assert_eq!(
        best["accuracy"], cv["accuracy"],
        "held-out predictions must match cross-validation"
    );

    let evaluated = stdout_json(&softmesh(&[
        "classify", "eval", data, "--model", model, "--json",
    ]));
    assert_eq!(confusion_total(&evaluated), 45);
    let diagonal: u64 = (0..3)
        .map(|i| evaluated["confusion"]["counts"][i][i].as_u64().unwrap())
        .sum();
    assert_eq!(evaluated["correct"].as_u64(), Some(diagonal));

    let text = softmesh(&["classify", "eval", data, "--model", model]);
    let text = String::from_utf8_lossy(&text.stdout);
    assert!(
        text.contains("rows true, columns predicted") && text.contains("Wilson 95 %"),
        "{text}"
    );
}

#[test]
fn fixed_k_is_reported_and_used() {
    let data = temp_file("fixed-k.csv", &to_csv(&synthetic_grasps(4, 10, 6.0)));
    let model = temp_path("fixed-k.json");
    let out = softmesh(&[
        "classify",
        "train",
        data.to_str().unwrap(),
        "--output",
        model.to_str().unwrap(),
        "--k",
        "3",
    ]);
    assert!(out.status.success(), "{}", describe(&out));
    let text = String::from_utf8_lossy(&out.stdout);
    assert!(text.contains("k = 3"), "{text}");
    let saved = std::fs::read_to_string(&model).unwrap();
    let saved: serde_json::Value = serde_json::from_str(&saved).unwrap();
    assert_eq!(saved["k"], 3);
}

#[test]
fn bad_csv_exits_2_with_the_line_number() {
    let good = "1.01,1.02,1.03,1.01,1.02,1.03,circle";
    let cases = [
        (
            "missing label",
            format!("{HEADER}\n{good}\n1.0,1.0,1.0,1.0,1.0,1.0,\n"),
            "line 3",
        ),
        (
            "non-numeric",
            format!("{HEADER}\n{good}\n{good}\n1.0,abc,1.0,1.0,1.0,1.0,square\n"),
            "line 4",
        ),
        (
            "wrong column count",
            format!("{HEADER}\n{good}\n1.0,1.0,1.0,1.0,1.0,square\n"),
            "line 3",
        ),
        (
            "unknown class",
            format!("{HEADER}\n# comment\n{good}\n1,1,1,1,1,1,hexagon\n"),
            "line 4",
        ),
    ];
    for (what, text, line) in cases {
        let data = temp_file(&format!("bad-{}.csv", what.replace(' ', "-")), &text);
        let model = temp_path("bad-knn.json");
        let out = softmesh(&[
            "classify",
            "train",
            data.to_str().unwrap(),
            "--output",
            model.to_str().unwrap(),
        ]);
        assert_eq!(out.status.code(), Some(2), "{what}\n{}", describe(&out));
        let stderr = String::from_utf8_lossy(&out.stderr);
        assert!(
            stderr.contains(line),
            "{what}: expected {line:?}\n{}",
            describe(&out)
        );
    }
}

#[test]
fn unsupported_inputs_exit_2() {
    let model = temp_path("unused-knn.json");
    let model = model.to_str().unwrap();
    // A .mcap file that is not an MCAP recording.
    let not_mcap = temp_file("not-a-recording.mcap", "a1,a2,a3,b1,b2,b3,label\n");
    let out = softmesh(&[
        "classify",
        "train",
        not_mcap.to_str().unwrap(),
        "--output",
        model,
    ]);
    assert_eq!(out.status.code(), Some(2), "{}", describe(&out));
    assert!(
        String::from_utf8_lossy(&out.stderr).contains("MCAP"),
        "{}",
        describe(&out)
    );

    // More folds than samples.
    let data = temp_file("tiny.csv", &to_csv(&synthetic_grasps(6, 1, 6.0)));
    let out = softmesh(&[
        "classify",
        "train",
        data.to_str().unwrap(),
        "--output",
        model,
        "--folds",
        "5",
    ]);
    assert_eq!(out.status.code(), Some(2), "{}", describe(&out));

    // A model for six features evaluated on five.
    let train = temp_file("six.csv", &to_csv(&synthetic_grasps(7, 10, 6.0)));
    assert!(softmesh(&[
        "classify",
        "train",
        train.to_str().unwrap(),
        "--output",
        model
    ])
    .status
    .success());
    let five = temp_file("five.csv", "a1,a2,a3,b1,b2,label\n1,1,1,1,1,circle\n");
    let out = softmesh(&["classify", "eval", five.to_str().unwrap(), "--model", model]);
    assert_eq!(out.status.code(), Some(2), "{}", describe(&out));

    let not_a_model = temp_file("not-a-model.json", "{\"format\": \"other\"}");
    let out = softmesh(&[
        "classify",
        "eval",
        train.to_str().unwrap(),
        "--model",
        not_a_model.to_str().unwrap(),
    ]);
    assert_eq!(out.status.code(), Some(2), "{}", describe(&out));
}
