//! The documented fusion config in deploy/ parses and resolves.

use std::path::Path;

use softmesh_fusion_service::config::IngestTransport;
use softmesh_fusion_service::RawServiceConfig;
use softmesh_transport::{ZenohMode, ZenohSettings};

#[test]
fn deploy_fusion_toml_parses_and_resolves_with_its_devices() {
    let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../deploy/fusion.toml");
    let raw = RawServiceConfig::from_file(&path).expect("deploy/fusion.toml parses");
    let config = raw.resolve(path.parent().unwrap()).expect("and resolves");
    assert_eq!(config.node, "fusion");
    assert_eq!(config.ingest, IngestTransport::Auto);
    assert_eq!(
        config.ingest_queue,
        softmesh_fusion_service::config::DEFAULT_INGEST_QUEUE,
        "the documented ingest queue is the default"
    );
    assert_eq!(config.engine.mesh, softmesh_schema::Mesh::default());
    let joints: Vec<_> = config
        .engine
        .joints
        .iter()
        .map(|j| j.device.as_str())
        .collect();
    assert_eq!(joints, ["j1", "j2"]);
    assert_eq!(config.engine.chains[0].joints, ["j1", "j2"]);
    assert_eq!(config.engine.grippers[0].device, "gripper");
    assert!(config.classifier.is_none());
    assert!(config.ros2.is_none(), "ROS 2 output is documented off");
    assert_eq!(
        raw.discovery,
        softmesh_fusion_service::config::RawDiscovery {
            extras: Some(softmesh_fusion::discovery::Extras::Ignore),
            drop_after_s: Some(softmesh_fusion_service::config::DEFAULT_DROP_AFTER_S),
        },
        "[discovery] documents its defaults"
    );
    assert!(
        !config.discovery.enabled,
        "a configured device list turns discovery off"
    );
}

#[test]
fn deploy_fusion_toml_without_its_device_tables_fuses_what_the_agents_describe() {
    let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../deploy/fusion.toml");
    let text = std::fs::read_to_string(&path).unwrap();
    let cut = text.find("\n[[engine.").expect("the demo's device tables");
    let zero_config = RawServiceConfig::from_toml_str(&text[..cut], &path).unwrap();
    assert!(
        zero_config.discovery.drop_after_s.is_some(),
        "[discovery] is kept"
    );
    let config = zero_config.resolve(path.parent().unwrap()).unwrap();
    assert!(config.engine.joints.is_empty());
    assert!(config.discovery.enabled);
    assert_eq!(
        config.discovery.drop_after,
        std::time::Duration::from_secs(10)
    );
    let bad = text[..cut].replace("drop_after_s = 10.0", "drop_after_s = 0.0");
    let refused = RawServiceConfig::from_toml_str(&bad, &path)
        .unwrap()
        .resolve(path.parent().unwrap());
    assert!(refused.is_err(), "a drop time of 0 s is refused");
}

#[test]
fn the_documented_ros2_section_turned_on_publishes_under_the_site_namespace() {
    let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../deploy/fusion.toml");
    let text = std::fs::read_to_string(&path).unwrap();
    let off = "enabled = false ";
    assert!(
        text.contains(off),
        "deploy/fusion.toml documents [ros2] enabled"
    );
    let text = text
        .replace(off, "enabled = true ")
        .replace("# namespace = ", "namespace = ")
        .replace("# frame_prefix = ", "frame_prefix = ")
        .replace("# node_name = ", "node_name = ");
    let raw = RawServiceConfig::from_toml_str(&text, &path).expect("parses with [ros2] on");
    let ros2 = raw
        .resolve(path.parent().unwrap())
        .expect("and resolves")
        .ros2
        .expect("enabled");
    assert_eq!(ros2.domain_id, 0);
    assert_eq!(ros2.depth, 10);
    assert_eq!(ros2.node_name, "softmesh_fusion");
    assert_eq!(ros2.naming.topic("j1", "pose"), "/softmesh/lab/j1/pose");
    assert_eq!(ros2.naming.frame("j1", "base"), "j1_base");
    assert_eq!(ros2.distro, softmesh_ros2::rmw::Distro::Jazzy);
    let humble = text.replace("distro = \"jazzy\"", "distro = \"humble\"");
    let raw = RawServiceConfig::from_toml_str(&humble, &path).expect("parses with humble");
    assert_eq!(
        raw.resolve(path.parent().unwrap())
            .unwrap()
            .ros2
            .unwrap()
            .distro,
        softmesh_ros2::rmw::Distro::Humble
    );
}

#[test]
fn an_unknown_key_in_ros2_is_an_error_naming_it() {
    let err = RawServiceConfig::from_toml_str(
        "[ros2]
domain = 3
",
        Path::new("x.toml"),
    )
    .unwrap_err();
    assert!(err.to_string().contains("domain"), "{err}");
}

#[test]
fn the_documented_domain_line_of_deploy_fusion_toml_sets_the_mesh_domain() {
    let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../deploy/fusion.toml");
    let text = std::fs::read_to_string(&path).unwrap();
    let commented = "# domain = \"7\"";
    assert!(
        text.contains(commented),
        "deploy/fusion.toml documents `domain`"
    );
    let text = text.replace(commented, "domain = \"7\"");
    let raw = RawServiceConfig::from_toml_str(&text, &path).expect("parses with a domain");
    let config = raw.resolve(path.parent().unwrap()).expect("and resolves");
    assert_eq!(
        config.engine.mesh,
        softmesh_schema::Mesh::new("lab", Some("7")).unwrap()
    );
}

#[test]
fn an_unknown_key_in_the_fusion_config_is_an_error_naming_it() {
    let err = RawServiceConfig::from_toml_str("nodes = \"x\"\n", Path::new("x.toml")).unwrap_err();
    assert!(err.to_string().contains("nodes"), "{err}");
}

#[test]
fn an_ingest_queue_of_no_samples_or_too_many_is_refused_naming_the_bounds() {
    for size in [0, softmesh_fusion_service::config::MAX_INGEST_QUEUE + 1] {
        let raw = RawServiceConfig::from_toml_str(
            &format!("ingest_queue = {size}\n"),
            Path::new("x.toml"),
        )
        .unwrap();
        let err = raw.resolve(Path::new(".")).unwrap_err();
        assert!(err.to_string().contains("ingest_queue"), "{err}");
    }
    let raw = RawServiceConfig::from_toml_str("ingest_queue = 8\n", Path::new("x.toml")).unwrap();
    assert_eq!(raw.resolve(Path::new(".")).unwrap().ingest_queue, 8);
}

#[test]
fn an_impossible_zenoh_endpoint_in_the_config_is_refused_before_zenoh_sees_it() {
    let raw = RawServiceConfig::from_toml_str(
        "[zenoh]\nconnect = [\"tcp/999.1.1.1:7447\"]\n",
        Path::new("x.toml"),
    )
    .unwrap();
    let err = raw.resolve(Path::new(".")).unwrap_err().to_string();
    assert!(
        err.contains("bad Zenoh endpoint") && err.contains("not an IPv4 address"),
        "{err}"
    );
}

#[test]
fn deploy_router_json5_is_a_valid_zenoh_router_config() {
    let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../deploy/router.json5");
    // As `zenohd -c` reads it: a router's config.
    let text = std::fs::read_to_string(&path).expect("deploy/router.json5 is readable");
    assert!(text.contains(r#"mode: "router""#), "{text}");
    // As `softmesh router --config` reads it: Zenoh accepts the file, and
    // its listen endpoint is kept.
    let settings = ZenohSettings {
        mode: ZenohMode::Router,
        config_file: Some(path),
        ..ZenohSettings::default()
    };
    let config = settings
        .to_config()
        .expect("deploy/router.json5 is a Zenoh config");
    let resolved = format!("{config}");
    assert!(resolved.contains("tcp/0.0.0.0:7447"), "{resolved}");
}

#[test]
fn check_config_into_a_reader_that_stops_early_is_no_error() {
    // `softmesh-fusion --check-config | head -1`: the pipe is closed
    // before anything is written.
    let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../deploy/fusion.toml");
    let mut child = std::process::Command::new(env!("CARGO_BIN_EXE_softmesh-fusion"))
        .args(["--config", path.to_str().unwrap(), "--check-config"])
        .stdout(std::process::Stdio::piped())
        .stderr(std::process::Stdio::piped())
        .spawn()
        .expect("runs softmesh-fusion");
    drop(child.stdout.take());
    let out = child.wait_with_output().expect("it ends");
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert!(out.status.success(), "{stderr}");
    assert!(!stderr.contains("panicked"), "{stderr}");
}

#[test]
fn deploy_fusion_toml_documents_the_calibration_keys_and_its_calibration_file_line_resolves() {
    let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../deploy/fusion.toml");
    let text = std::fs::read_to_string(&path).unwrap();
    for documented in [
        "softmesh/<site>/calibration/<device>",
        "softmesh/<site>/admin/<node>/calibration",
    ] {
        assert!(
            text.contains(documented),
            "deploy/fusion.toml names {documented}"
        );
    }
    let commented = "# calibration_file = \"calibration.toml\"";
    assert!(text.contains(commented));
    let text = text.replace(commented, "calibration_file = \"calibration.toml\"");
    let raw = RawServiceConfig::from_toml_str(&text, &path).expect("parses");
    let config = raw
        .resolve(path.parent().unwrap())
        .expect("deploy/calibration.toml loads");
    let served = config
        .calibration_text
        .expect("the text is kept to be served");
    assert!(
        served.contains("# fitted_from = "),
        "deploy/calibration.toml documents fitted_from"
    );
    let versioned =
        softmesh_fusion::calibration_version::VersionedCalibration::from_toml(&served).unwrap();
    assert_eq!(versioned.calibration, config.calibration);
}
