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
                site: "lab".into(),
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
                site: "lab".into(),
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
            site: "lab".into(),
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
                site: "lab".into(),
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
