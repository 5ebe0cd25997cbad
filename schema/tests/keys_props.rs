//! Property tests for key-expression builders and the parser.

use proptest::prelude::*;
use softmesh_schema::keys::{self, FusedKind, KeyExpr, ParsedKey};
use softmesh_schema::Mesh;

fn segment() -> impl Strategy<Value = String> {
    "[A-Za-z0-9_.-]{1,64}"
}

/// A sensor name: any segment but the reserved `cycle`.
fn sensor() -> impl Strategy<Value = String> {
    segment().prop_filter("`cycle` is reserved", |s| s != keys::CYCLE)
}

/// A segment that breaks the rules: empty, too long, or holding a
/// reserved or non-ASCII character.
fn bad_segment() -> impl Strategy<Value = String> {
    prop_oneof![
        Just(String::new()),
        "[a-z]{65,80}",
        ("[a-z]{0,8}", "[/*$?# \\\\:@é]", "[a-z]{0,8}").prop_map(|(a, b, c)| format!("{a}{b}{c}")),
    ]
}

fn fused_kind() -> impl Strategy<Value = FusedKind> {
    proptest::sample::select(FusedKind::ALL.to_vec())
}

/// A mesh: any site, with no domain or any domain.
fn mesh() -> impl Strategy<Value = Mesh> {
    (segment(), proptest::option::of(segment()))
        .prop_map(|(site, domain)| Mesh::new(&site, domain.as_deref()).unwrap())
}

fn parsed_key() -> impl Strategy<Value = ParsedKey> {
    prop_oneof![
        (mesh(), segment(), sensor()).prop_map(|(mesh, device, sensor)| ParsedKey::Raw {
            mesh,
            device,
            sensor
        }),
        (mesh(), segment()).prop_map(|(mesh, device)| ParsedKey::RawCycle { mesh, device }),
        (mesh(), segment(), fused_kind()).prop_map(|(mesh, device, kind)| ParsedKey::Fused {
            mesh,
            device,
            kind
        }),
        (mesh(), segment()).prop_map(|(mesh, node)| ParsedKey::Health { mesh, node }),
        (mesh(), segment(), segment()).prop_map(|(mesh, device, what)| ParsedKey::Truth {
            mesh,
            device,
            what
        }),
    ]
}

proptest! {
    #[test]
    fn parse_of_built_key_returns_the_same_parts(parts in parsed_key()) {
        let key = parts.key_expr().unwrap();
        match parts.mesh().domain() {
            None => prop_assert!(key.as_str().starts_with("softmesh/")),
            Some(d) => {
                let prefix = format!("softmesh.{d}/");
                prop_assert!(key.as_str().starts_with(&prefix));
            }
        }
        prop_assert!(!key.is_wildcard());
        prop_assert_eq!(KeyExpr::parse(key.as_str()).unwrap(), parts);
    }

    #[test]
    fn builders_reject_any_bad_segment_in_any_position(
        bad in bad_segment(),
        ok in segment(),
        kind in fused_kind(),
        pos in 0usize..3
    ) {
        let seg = |i: usize| if i == pos { bad.clone() } else { ok.clone() };
        prop_assert!(keys::raw(seg(0), seg(1), seg(2)).is_err());
        if pos < 2 {
            prop_assert!(keys::raw_cycle(seg(0), seg(1)).is_err());
        }
        prop_assert!(keys::truth(seg(0), seg(1), seg(2)).is_err());
        if pos < 2 {
            prop_assert!(keys::fused(seg(0), seg(1), kind).is_err());
            prop_assert!(keys::health(seg(0), seg(1)).is_err());
            prop_assert!(keys::fused_device_all(seg(0), seg(1)).is_err());
        }
        if pos == 0 {
            prop_assert!(keys::raw_all(&bad).is_err());
            prop_assert!(keys::fused_all(&bad).is_err());
        }
    }

    #[test]
    fn parse_never_panics_on_arbitrary_text(text in "\\PC{0,80}") {
        if let Ok(parts) = KeyExpr::parse(&text) {
            let rebuilt = parts.key_expr().unwrap();
            prop_assert_eq!(rebuilt.as_str(), text.as_str());
        }
    }

    #[test]
    fn wildcards_cover_built_keys(site in segment(), device in segment(), kind in fused_kind()) {
        let key = keys::fused(&site, &device, kind).unwrap();
        let device_all = keys::fused_device_all(&site, &device).unwrap();
        let all = keys::fused_all(&site).unwrap();
        prop_assert!(key.as_str().starts_with(device_all.as_str().trim_end_matches('*')));
        prop_assert!(key.as_str().starts_with(all.as_str().trim_end_matches("**")));
    }
}
