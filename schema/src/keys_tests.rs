//! Unit tests of the key builders and the parser.

use super::*;

mod builders {
    use super::*;

    #[test]
    fn builders_produce_documented_layout() {
        assert_eq!(
            raw("lab", "j1", "a1").unwrap().as_str(),
            "softmesh/lab/raw/j1/a1"
        );
        assert_eq!(
            fused(DEFAULT_SITE, "finger-left", FusedKind::Contact)
                .unwrap()
                .to_string(),
            "softmesh/lab/fused/finger-left/contact"
        );
        assert_eq!(
            health("lab", "edge0").unwrap().as_str(),
            "softmesh/lab/health/edge0"
        );
        assert_eq!(
            truth("lab", "j1", "force").unwrap().as_str(),
            "softmesh/lab/truth/j1/force"
        );
    }

    #[test]
    fn wildcard_helpers_produce_documented_patterns() {
        assert_eq!(raw_all("lab").unwrap().as_str(), "softmesh/lab/raw/**");
        assert_eq!(fused_all("lab").unwrap().as_str(), "softmesh/lab/fused/**");
        assert_eq!(
            fused_device_all("lab", "j1").unwrap().as_str(),
            "softmesh/lab/fused/j1/*"
        );
        assert_eq!(health_all("lab").unwrap().as_str(), "softmesh/lab/health/*");
        assert_eq!(truth_all("lab").unwrap().as_str(), "softmesh/lab/truth/**");
        assert!(raw_all("lab").unwrap().is_wildcard());
        assert!(!raw("lab", "j1", "a1").unwrap().is_wildcard());
    }

    #[test]
    fn builders_reject_reserved_characters_in_every_segment() {
        for bad in [
            "",
            "a/b",
            "*",
            "**",
            "a$",
            "a?",
            "a#",
            "a b",
            &"x".repeat(65),
        ] {
            assert!(raw(bad, "d", "s").is_err(), "site {bad:?}");
            assert!(raw("lab", bad, "s").is_err(), "device {bad:?}");
            assert!(raw("lab", "d", bad).is_err(), "sensor {bad:?}");
            assert!(fused(bad, "d", FusedKind::Pose).is_err());
            assert!(fused("lab", bad, FusedKind::Pose).is_err());
            assert!(health(bad, "n").is_err());
            assert!(health("lab", bad).is_err());
            assert!(truth("lab", bad, "w").is_err());
            assert!(truth("lab", "d", bad).is_err());
            assert!(raw_all(bad).is_err());
            assert!(fused_device_all("lab", bad).is_err());
        }
    }

    #[test]
    fn segment_error_names_the_role() {
        match raw("lab", "j/1", "a1") {
            Err(SchemaError::InvalidKeySegment { role, value, .. }) => {
                assert_eq!(role, "device");
                assert_eq!(value, "j/1");
            }
            other => panic!("unexpected {other:?}"),
        }
    }

    #[test]
    fn site_defaults_to_lab_and_validates() {
        assert_eq!(Site::default().as_str(), DEFAULT_SITE);
        assert!(Site::new("bench-2").is_ok());
        assert!(Site::new("a/b").is_err());
        let site = Site::new("bench").unwrap();
        assert_eq!(
            raw(&site, "j1", "a1").unwrap().as_str(),
            "softmesh/bench/raw/j1/a1"
        );
    }

    #[test]
    fn fused_kind_string_round_trips() {
        for (i, kind) in FusedKind::ALL.into_iter().enumerate() {
            assert_eq!(kind.as_str().parse::<FusedKind>().unwrap(), kind);
            assert_eq!(kind.index(), i);
        }
        assert_eq!(
            "torque".parse::<FusedKind>(),
            Err(SchemaError::UnknownFusedKind("torque".into()))
        );
    }

    #[test]
    fn parse_inverts_every_builder() {
        let keys = [
            raw("lab", "j1", "a1").unwrap(),
            fused("lab", "gripper", FusedKind::Grasp).unwrap(),
            health("lab", "edge0").unwrap(),
            truth("lab", "j1", "force").unwrap(),
        ];
        for key in keys {
            let parsed = KeyExpr::parse(key.as_str()).unwrap();
            assert_eq!(parsed.site(), "lab");
            assert_eq!(parsed.key_expr().unwrap(), key);
        }
        assert_eq!(
            KeyExpr::parse("softmesh/lab/fused/j1/wrench").unwrap(),
            ParsedKey::Fused {
                mesh: Mesh::new("lab", None).unwrap(),
                device: "j1".into(),
                kind: FusedKind::Wrench
            }
        );
    }

    #[test]
    fn parse_rejects_malformed_keys() {
        for bad in [
            "",
            "softmesh",
            "softmesh/lab",
            "other/lab/raw/j1/a1",
            "softmesh/lab/raw/j1",
            "softmesh/lab/raw/j1/a1/extra",
            "softmesh/lab/raw/**",
            "softmesh/lab/fused/j1/*",
            "softmesh/lab/fused/j1/torque",
            "softmesh/lab/health",
            "softmesh/lab/health/a/b",
            "softmesh/lab/bogus/a/b",
            "softmesh//raw/j1/a1",
            "softmesh/lab/raw/j1/",
        ] {
            assert!(KeyExpr::parse(bad).is_err(), "{bad:?} should not parse");
        }
    }
}

mod cycle {
    use super::*;

    #[test]
    fn raw_cycle_builds_the_documented_key_and_parses_back_as_a_cycle() {
        let key = raw_cycle("lab", "j1").unwrap();
        assert_eq!(key.as_str(), "softmesh/lab/raw/j1/cycle");
        let parsed = KeyExpr::parse(key.as_str()).unwrap();
        assert_eq!(
            parsed,
            ParsedKey::RawCycle {
                mesh: Mesh::new("lab", None).unwrap(),
                device: "j1".into()
            }
        );
        assert_eq!(parsed.site(), "lab");
        assert_eq!(parsed.key_expr().unwrap(), key);
        assert!(raw_cycle("lab", "j/1").is_err());
        assert!(raw_cycle("l b", "j1").is_err());
        assert!(KeyExpr::parse("softmesh/lab/raw/j 1/cycle").is_err());
    }

    #[test]
    fn cycle_is_a_reserved_sensor_name_and_the_error_says_so() {
        let err = raw("lab", "j1", CYCLE).unwrap_err();
        assert!(
            matches!(&err, SchemaError::ReservedSegment { role: "sensor", value, .. } if value == "cycle"),
            "{err:?}"
        );
        let text = err.to_string();
        assert!(
            text.contains("reserved") && text.contains("raw_cycle"),
            "{text}"
        );
        assert!(validate_sensor("cycle").is_err());
        assert!(validate_sensor("cycles").is_ok());
        assert!(validate_sensor("Cycle").is_ok());
        let raw_parts = ParsedKey::Raw {
            mesh: Mesh::new("lab", None).unwrap(),
            device: "j1".into(),
            sensor: CYCLE.into(),
        };
        assert!(raw_parts.key_expr().is_err());
    }

    #[test]
    fn the_device_wildcard_covers_the_cycle_key() {
        let all = raw_device_all("lab", "j1").unwrap();
        let cycle = raw_cycle("lab", "j1").unwrap();
        assert!(cycle
            .as_str()
            .starts_with(all.as_str().trim_end_matches('*')));
    }
}

mod bus {
    use super::*;

    #[test]
    fn bus_cycle_builds_the_documented_key_and_parses_back_as_a_bus_cycle() {
        let key = bus_cycle("lab", "edge-1").unwrap();
        assert_eq!(key.as_str(), "softmesh/lab/bus/edge-1");
        let parsed = KeyExpr::parse(key.as_str()).unwrap();
        assert_eq!(
            parsed,
            ParsedKey::BusCycle {
                mesh: Mesh::new("lab", None).unwrap(),
                node: "edge-1".into()
            }
        );
        assert_eq!(parsed.site(), "lab");
        assert_eq!(parsed.key_expr().unwrap(), key);
        assert!(bus_cycle("lab", "e/1").is_err());
        assert!(KeyExpr::parse("softmesh/lab/bus/edge-1/extra").is_err());
        assert!(KeyExpr::parse("softmesh/lab/bus").is_err());
    }

    #[test]
    fn the_site_bus_wildcard_covers_every_agent_and_nothing_raw() {
        let all = bus_all("lab").unwrap();
        assert_eq!(all.as_str(), "softmesh/lab/bus/*");
        let prefix = all.as_str().trim_end_matches('*');
        assert!(bus_cycle("lab", "edge-1")
            .unwrap()
            .as_str()
            .starts_with(prefix));
        assert!(!raw("lab", "j1", "a1").unwrap().as_str().starts_with(prefix));
    }
}

mod alive {
    use super::*;

    #[test]
    fn alive_token_round_trips_through_parse() {
        let key = alive("lab", "host-1", "edge", "j1").unwrap();
        assert_eq!(key.as_str(), "softmesh/lab/alive/host-1/edge/j1");
        let token = parse_alive(key.as_str()).unwrap();
        assert_eq!(
            (token.host.as_str(), token.device.as_str()),
            ("host-1", "j1")
        );
        assert!(parse_alive("softmesh/lab/raw/j1/a1").is_err());
        assert!(alive("lab", "bad/host", "edge", "j1").is_err());
        assert_eq!(token.tag, None);
    }

    #[test]
    fn a_described_token_carries_its_tag_and_parses_back() {
        let key = alive_described("lab", "h", "edge", "j1", "joint.0a1b2c3d").unwrap();
        assert_eq!(key.as_str(), "softmesh/lab/alive/h/edge/j1/joint.0a1b2c3d");
        let token = parse_alive(key.as_str()).unwrap();
        assert_eq!(token.device, "j1");
        assert_eq!(token.tag.as_deref(), Some("joint.0a1b2c3d"));
        assert!(alive_described("lab", "h", "edge", "j1", "a/b").is_err());
        assert!(parse_alive("softmesh/lab/alive/h/edge/j1/t/x").is_err());
    }

    #[test]
    fn device_keys_name_one_device_or_all() {
        assert_eq!(
            device("lab", "j1").unwrap().as_str(),
            "softmesh/lab/device/j1"
        );
        assert_eq!(device_all("lab").unwrap().as_str(), "softmesh/lab/device/*");
        assert!(device("lab", "j*").is_err());
    }

    #[test]
    fn user_key_expressions_accept_wildcards_and_reject_bad_segments() {
        assert!(KeyExpr::from_user("softmesh/lab/fused/**")
            .unwrap()
            .is_wildcard());
        assert!(KeyExpr::from_user("softmesh/*/raw/j1/a1").is_ok());
        for bad in ["", "softmesh//x", "softmesh/l?b", "a/b c", "softmesh/***"] {
            assert!(KeyExpr::from_user(bad).is_err(), "{bad}");
        }
    }

    #[test]
    fn to_segment_makes_any_text_a_valid_segment() {
        for text in ["my host.local", "", "a/b*c", &"x".repeat(100)] {
            assert!(
                validate_segment("host", &to_segment(text)).is_ok(),
                "{text}"
            );
        }
        assert_eq!(to_segment("robot-01.lab"), "robot-01.lab");
    }
}

mod domain {
    use super::*;
    use crate::mesh::{choose_domain, Domain};

    fn mesh(site: &str, domain: Option<&str>) -> Mesh {
        Mesh::new(site, domain).unwrap()
    }

    #[test]
    fn a_mesh_without_a_domain_keeps_the_classic_layout() {
        let plain = mesh("lab", None);
        assert_eq!(
            raw(&plain, "j1", "a1").unwrap(),
            raw("lab", "j1", "a1").unwrap()
        );
        assert_eq!(
            raw(&plain, "j1", "a1").unwrap().as_str(),
            "softmesh/lab/raw/j1/a1"
        );
        assert_eq!(
            alive(&plain, "h", "edge", "j1").unwrap().as_str(),
            "softmesh/lab/alive/h/edge/j1"
        );
        assert_eq!(
            fused_all(Mesh::default()).unwrap().as_str(),
            "softmesh/lab/fused/**"
        );
    }

    #[test]
    fn a_domain_scopes_every_key_in_its_first_segment() {
        let seven = mesh("lab", Some("7"));
        let scoped = [
            raw(&seven, "j1", "a1").unwrap(),
            raw_cycle(&seven, "j1").unwrap(),
            bus_cycle(&seven, "edge-1").unwrap(),
            bus_all(&seven).unwrap(),
            fused(&seven, "j1", FusedKind::Pose).unwrap(),
            fused_all(&seven).unwrap(),
            fused_device_all(&seven, "j1").unwrap(),
            health(&seven, "edge").unwrap(),
            health_all(&seven).unwrap(),
            truth(&seven, "j1", "pose").unwrap(),
            truth_all(&seven).unwrap(),
            raw_all(&seven).unwrap(),
            raw_device_all(&seven, "j1").unwrap(),
            alive(&seven, "h", "edge", "j1").unwrap(),
            alive_all(&seven).unwrap(),
        ];
        for key in &scoped {
            assert!(key.as_str().starts_with("softmesh.7/lab/"), "{key}");
        }
        assert_eq!(scoped[0].as_str(), "softmesh.7/lab/raw/j1/a1");
        // The iceoryx2 service names are the keys: two domains never share one.
        assert_ne!(
            raw(&seven, "j1", "a1").unwrap(),
            raw(mesh("lab", Some("8")), "j1", "a1").unwrap()
        );
        assert_ne!(
            raw(&seven, "j1", "a1").unwrap(),
            raw("lab", "j1", "a1").unwrap()
        );
    }

    #[test]
    fn the_classic_wildcards_do_not_reach_into_a_domain() {
        // Zenoh's `*` matches one whole segment: `softmesh/**` and
        // `softmesh/lab/**` cannot match `softmesh.7/...`.
        let key = raw(mesh("lab", Some("7")), "j1", "a1").unwrap();
        assert!(!key.as_str().starts_with("softmesh/"));
        assert!(!key
            .as_str()
            .starts_with(raw_all("lab").unwrap().as_str().trim_end_matches("**")));
    }

    #[test]
    fn parse_returns_the_mesh_and_inverts_the_scoped_builders() {
        let m = mesh("site-b", Some("demo-1a.2"));
        for key in [
            raw(&m, "j1", "a1").unwrap(),
            raw_cycle(&m, "j1").unwrap(),
            bus_cycle(&m, "edge").unwrap(),
            fused(&m, "gripper.finger_a", FusedKind::Shape).unwrap(),
            health(&m, "fusion").unwrap(),
            truth(&m, "j1", "pose").unwrap(),
        ] {
            let parsed = KeyExpr::parse(key.as_str()).unwrap();
            assert_eq!(parsed.mesh(), &m, "{key}");
            assert_eq!(parsed.site(), "site-b");
            assert_eq!(parsed.key_expr().unwrap(), key);
        }
        let token = parse_alive(alive(&m, "h", "edge", "j1").unwrap().as_str()).unwrap();
        assert_eq!(
            (token.site.as_str(), token.node.as_str()),
            ("site-b", "edge")
        );
        assert_eq!(
            KeyExpr::parse("softmesh/lab/raw/j1/a1").unwrap().mesh(),
            &Mesh::default()
        );
    }

    #[test]
    fn bad_domains_and_roots_are_refused_with_the_role_named() {
        for bad in ["", "a/b", "*", "a b", "a$", &"x".repeat(65)] {
            assert!(Mesh::new("lab", Some(bad)).is_err(), "{bad:?}");
            assert!(Domain::new(bad).is_err(), "{bad:?}");
        }
        match Mesh::new("lab", Some("a b")) {
            Err(SchemaError::InvalidKeySegment { role, .. }) => assert_eq!(role, "domain"),
            other => panic!("unexpected {other:?}"),
        }
        for bad in [
            "softmesh./lab/raw/j1/a1",
            "softmeshx/lab/raw/j1/a1",
            "softmesh.a b/lab/raw/j1/a1",
            "other.7/lab/raw/j1/a1",
        ] {
            assert!(KeyExpr::parse(bad).is_err(), "{bad:?}");
            assert!(parse_alive(&bad.replace("raw/j1/a1", "alive/h/n/d")).is_err());
        }
    }

    #[test]
    fn the_domain_comes_from_the_flag_then_the_config_then_the_environment() {
        assert_eq!(choose_domain(Some("f"), Some("c"), Some("e")), Some("f"));
        assert_eq!(choose_domain(None, Some("c"), Some("e")), Some("c"));
        assert_eq!(choose_domain(None, None, Some("e")), Some("e"));
        assert_eq!(choose_domain(None, None, Some(" e ")), Some("e"));
        assert_eq!(choose_domain(None, None, Some("")), None);
        assert_eq!(choose_domain(None, None, None), None);
    }

    #[test]
    fn a_mesh_says_what_it_is() {
        assert_eq!(mesh("lab", None).to_string(), "site lab");
        assert_eq!(mesh("lab", Some("7")).to_string(), "site lab, domain 7");
    }
}

#[test]
fn calibration_keys_name_the_device_or_the_fusion_node_under_the_mesh_root() {
    assert_eq!(
        calibration("lab", "j1").unwrap().as_str(),
        "softmesh/lab/calibration/j1"
    );
    assert_eq!(
        calibration_all("lab").unwrap().as_str(),
        "softmesh/lab/calibration/*"
    );
    let mesh = crate::Mesh::new("lab", Some("7")).unwrap();
    assert_eq!(
        calibration_push(&mesh, "fusion").unwrap().as_str(),
        "softmesh.7/lab/admin/fusion/calibration"
    );
    assert!(calibration("lab", "j/1").is_err());
    assert!(calibration_push("lab", "").is_err());
}
