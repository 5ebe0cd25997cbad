//! Key expression matching (`*` one segment, `**` any number), the rules
//! every transport's keys follow.

/// Whether `filter` matches every key `key` matches (`key` itself when it
/// has no wildcard). An invalid key expression on either side matches
/// nothing.
pub fn includes(filter: &str, key: &str) -> bool {
    match (parse(filter), parse(key)) {
        (Some(filter), Some(key)) => filter.includes(key),
        _ => false,
    }
}

/// Whether some key is matched by both `a` and `b`. An invalid key
/// expression on either side matches nothing.
pub fn intersects(a: &str, b: &str) -> bool {
    match (parse(a), parse(b)) {
        (Some(a), Some(b)) => a.intersects(b),
        _ => false,
    }
}

/// Whether `text` is a valid key expression.
pub fn is_key_expr(text: &str) -> bool {
    parse(text).is_some()
}

fn parse(text: &str) -> Option<&zenoh::key_expr::keyexpr> {
    zenoh::key_expr::keyexpr::new(text).ok()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_wildcard_includes_the_keys_under_it_and_not_others() {
        assert!(includes(
            "softmesh/lab/fused/**",
            "softmesh/lab/fused/j1/pose"
        ));
        assert!(includes(
            "softmesh/lab/*/j1/pose",
            "softmesh/lab/fused/j1/pose"
        ));
        assert!(!includes("softmesh/lab/fused/**", "softmesh/lab/raw/j1/a1"));
        assert!(!includes(
            "softmesh/lab/fused/j1/pose",
            "softmesh/lab/fused/**"
        ));
        assert!(includes("a/b", "a/b"));
    }

    #[test]
    fn intersection_is_symmetric_and_needs_a_common_key() {
        assert!(intersects(
            "softmesh/lab/fused/j1/pose",
            "softmesh/lab/fused/**"
        ));
        assert!(intersects(
            "softmesh/lab/fused/**",
            "softmesh/lab/fused/j1/pose"
        ));
        assert!(intersects("softmesh/*/fused/j1/pose", "softmesh/lab/**"));
        assert!(!intersects(
            "softmesh/lab/fused/j1/pose",
            "softmesh/lab/fused/j2/pose"
        ));
    }

    #[test]
    fn invalid_key_expressions_match_nothing() {
        assert!(!includes("", "a"));
        assert!(!includes("a//b", "a//b"));
        assert!(!intersects("a/b/", "a/b/"));
        assert!(!intersects("**", "not a key?x"));
        assert!(is_key_expr("softmesh/lab/fused/**"));
        assert!(!is_key_expr("softmesh//lab"));
    }
}
