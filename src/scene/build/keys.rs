//! Flat union descriptions (objects, materials, textures) carry every type's keys; each type
//! accepts only its own, and the first foreign key set is an error at the table's line.

/// The first key of `present` (each key with whether the table sets it, in the order errors
/// are reported) that is set but not in `allowed`.
pub(super) fn foreign_key<'k>(present: &[(&'k str, bool)], allowed: &[&str]) -> Option<&'k str> {
    present
        .iter()
        .find(|(key, set)| *set && !allowed.contains(key))
        .map(|&(key, _)| key)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_first_set_foreign_key_is_named() {
        let present = [("a", true), ("b", false), ("c", true), ("d", true)];
        assert_eq!(foreign_key(&present, &["a"]), Some("c"));
        assert_eq!(foreign_key(&present, &["a", "c", "d"]), None);
        assert_eq!(foreign_key(&[], &["a"]), None);
    }
}
