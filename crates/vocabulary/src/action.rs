//! Action ids and the selection mode.

/// An action of the gesture database: the index of its HMM, in the order actions were
/// found. Serialized as the bare number (databases and JSON results keep their format).
#[derive(
    Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord, Hash, serde::Serialize, serde::Deserialize,
)]
#[serde(transparent)]
pub struct ActionId(pub u32);

impl ActionId {
    /// The id as an index into per-action tables.
    #[must_use]
    pub const fn index(self) -> usize {
        self.0 as usize
    }
}

impl std::fmt::Display for ActionId {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        self.0.fmt(f)
    }
}

impl From<u32> for ActionId {
    fn from(v: u32) -> Self {
        ActionId(v)
    }
}

/// How the robot picks an action from the posterior of Eq. 3.
#[derive(
    Clone, Copy, Debug, Default, PartialEq, Eq, Hash, serde::Serialize, serde::Deserialize,
)]
pub enum Selection {
    /// The maximum a-posteriori action (what the paper does; ties: lowest action id).
    #[default]
    Map,
    /// A draw from the posterior ("probability matching", §V-B).
    Sample,
}

impl Selection {
    /// The lower-case name used on the command line and in JSON results.
    #[must_use]
    pub const fn name(self) -> &'static str {
        match self {
            Selection::Map => "map",
            Selection::Sample => "sample",
        }
    }

    /// The stable numeric code of the pipeline's `Decision` message.
    #[must_use]
    pub const fn code(self) -> u32 {
        match self {
            Selection::Map => 0,
            Selection::Sample => 1,
        }
    }

    /// The selection of a numeric code, `None` if unknown.
    #[must_use]
    pub const fn from_code(code: u32) -> Option<Self> {
        match code {
            0 => Some(Selection::Map),
            1 => Some(Selection::Sample),
            _ => None,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn an_action_id_is_its_number_on_the_wire() {
        assert_eq!(serde_json::to_string(&ActionId(7)).unwrap(), "7");
        let m: std::collections::BTreeMap<ActionId, u8> = [(ActionId(2), 1)].into();
        assert_eq!(serde_json::to_string(&m).unwrap(), r#"{"2":1}"#);
        let back: std::collections::BTreeMap<ActionId, u8> =
            serde_json::from_str(r#"{"2":1}"#).unwrap();
        assert_eq!(back, m);
        assert_eq!(ActionId(3).index(), 3);
        assert_eq!(ActionId(3).to_string(), "3");
        for s in [Selection::Map, Selection::Sample] {
            assert_eq!(Selection::from_code(s.code()), Some(s));
        }
        assert_eq!(Selection::from_code(2), None);
    }
}
