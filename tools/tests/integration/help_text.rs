//! `--help` says each thing once and only what is true: examples on lines
//! of their own, a default shown once, no claim that rosbag2 reads the
//! recordings (it plays ROS message types, not softmesh's JSON).

use std::process::Command;

fn help(args: &[&str]) -> String {
    let out = Command::new(env!("CARGO_BIN_EXE_softmesh"))
        .args(args)
        .arg("--help")
        .output()
        .unwrap();
    assert!(out.status.success(), "{args:?} --help");
    String::from_utf8(out.stdout).unwrap()
}

#[test]
fn every_example_of_classify_train_starts_its_own_line() {
    let text = help(&["classify", "train"]);
    let examples = text.matches("Example:").count();
    assert_eq!(examples, 2, "{text}");
    let starting_lines = text
        .lines()
        .filter(|l| l.trim_start().starts_with("Example:"))
        .count();
    assert_eq!(starting_lines, examples, "{text}");
}

#[test]
fn the_site_default_is_shown_once() {
    for command in [&["watch"][..], &["query"], &["record"], &["view"]] {
        let text = help(command);
        let site: String = text
            .split("--site")
            .nth(1)
            .and_then(|rest| rest.split("\n      --").next())
            .unwrap_or_else(|| panic!("{command:?}: no --site\n{text}"))
            .to_owned();
        assert_eq!(
            site.matches("[default: lab]").count(),
            1,
            "{command:?}: {site}"
        );
    }
}

#[test]
fn no_help_claims_rosbag2_reads_the_recordings() {
    for command in [&[][..], &["record"], &["replay"]] {
        let text = help(command);
        assert!(!text.contains("rosbag2"), "{command:?}: {text}");
    }
}
