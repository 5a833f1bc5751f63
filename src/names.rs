//! The spellings of the public option enums, written once: each enum's table gives `ALL`,
//! `name()`, `Display`, `FromStr`, serde (as the same strings) and [`Spelling`], so the CLI,
//! the service's query string, the Python package and JSON files all accept exactly the same
//! words.

/// The words of a public option enum ([`crate::Interp`], [`crate::EngineChoice`], ...): what
/// a command line, a query string or a file may spell it as. Implemented by every such enum,
/// so a front end (clap's value parser in the CLI) lists and parses them all the same way.
pub trait Spelling: Copy + std::str::FromStr<Err = crate::Error> + Send + Sync + 'static {
    /// Every value, in the order the CLI lists them.
    fn values() -> &'static [Self];
    /// The value's canonical spelling.
    fn spelling(self) -> &'static str;
    /// Other spellings `FromStr` accepts for it (`jpg` for `jpeg`), not listed in help.
    fn aliases(self) -> &'static [&'static str];
}

/// Implements `ALL`, `name`, `Display`, `FromStr`, serde and [`Spelling`] for a fieldless
/// enum from a table of `Variant => "spelling" | "alias" ...`; `$what` names the option in the
/// `FromStr` error (`own_from_str` instead of `$what`: all but `FromStr`, which the enum
/// writes itself).
macro_rules! spelled_enum {
    // Everything but `FromStr`, for an enum that parses itself (with its own message).
    ($ty:ident, own_from_str, { $($variant:ident => $name:literal $(| $alias:literal)*),+ $(,)? }) => {
        crate::names::spelled_enum!(@names $ty, { $($variant => $name $(| $alias)*),+ });
    };
    ($ty:ident, $what:literal, { $($variant:ident => $name:literal $(| $alias:literal)*),+ $(,)? }) => {
        crate::names::spelled_enum!(@names $ty, { $($variant => $name $(| $alias)*),+ });
        impl std::str::FromStr for $ty {
            type Err = crate::error::Error;

            /// Parses the spelling of [`name`](Self::name) (case-sensitive, as the CLI).
            fn from_str(s: &str) -> crate::error::Result<Self> {
                match s {
                    $($name $(| $alias)* => Ok($ty::$variant),)+
                    _ => Err(crate::error::Error::param(
                        $what,
                        format!(
                            "{:?} (use {})",
                            crate::error::clip(s),
                            crate::names::one_of(&[$($name),+])
                        ),
                    )),
                }
            }
        }
    };
    (@names $ty:ident, { $($variant:ident => $name:literal $(| $alias:literal)*),+ }) => {
        impl $ty {
            /// Every value, in the order the CLI lists them.
            pub const ALL: [$ty; [$($name),+].len()] = [$($ty::$variant),+];

            /// The value's spelling (the CLI's, the query string's and JSON's).
            pub const fn name(self) -> &'static str {
                match self {
                    $($ty::$variant => $name),+
                }
            }
        }

        impl std::fmt::Display for $ty {
            fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
                f.write_str(self.name())
            }
        }

        impl crate::names::Spelling for $ty {
            fn values() -> &'static [Self] {
                &Self::ALL
            }
            fn spelling(self) -> &'static str {
                self.name()
            }
            fn aliases(self) -> &'static [&'static str] {
                match self {
                    $($ty::$variant => &[$($alias),*]),+
                }
            }
        }

        impl serde::Serialize for $ty {
            fn serialize<S: serde::Serializer>(&self, s: S) -> Result<S::Ok, S::Error> {
                s.serialize_str(self.name())
            }
        }

        impl<'de> serde::Deserialize<'de> for $ty {
            fn deserialize<D: serde::Deserializer<'de>>(d: D) -> Result<Self, D::Error> {
                let s = <std::borrow::Cow<'de, str> as serde::Deserialize>::deserialize(d)?;
                s.parse().map_err(serde::de::Error::custom)
            }
        }
    };
}

pub(crate) use spelled_enum;

/// `a, b or c`.
pub(crate) fn one_of(names: &[&str]) -> String {
    match names {
        [] => String::new(),
        [one] => one.to_string(),
        [init @ .., last] => format!("{} or {last}", init.join(", ")),
    }
}

#[cfg(test)]
mod tests {
    use super::Spelling;
    use crate::batch::OutputFormat;
    use crate::rig::{SurfaceKind, SurroundProjection};
    use crate::{EngineChoice, Interp};

    /// Every value parses from its spelling and from each alias, and prints as its spelling.
    fn round_trips<T: Spelling + PartialEq + std::fmt::Debug + std::fmt::Display>() {
        for &v in T::values() {
            assert_eq!(v.spelling().parse::<T>().ok(), Some(v));
            assert_eq!(v.to_string(), v.spelling());
            for a in v.aliases() {
                assert_eq!(a.parse::<T>().ok(), Some(v), "alias {a}");
            }
        }
        assert!("no-such-word".parse::<T>().is_err());
    }

    #[test]
    fn spellings_and_aliases_parse() {
        round_trips::<Interp>();
        round_trips::<EngineChoice>();
        round_trips::<OutputFormat>();
        round_trips::<SurfaceKind>();
        round_trips::<SurroundProjection>();
        round_trips::<crate::realtime::LoopMode>();
        assert_eq!("jpg".parse::<OutputFormat>().ok(), Some(OutputFormat::Jpeg));
        assert_eq!(OutputFormat::Tiff.extension(), "tiff");
        assert_eq!(
            "reference".parse::<EngineChoice>().ok(),
            Some(EngineChoice::Reference)
        );
        assert_eq!(EngineChoice::Reference.spelling(), "cpu");
        // The rig file's words are the same as before (serde).
        let p: SurroundProjection = serde_json::from_str("\"cylindrical\"").unwrap_or_default();
        assert_eq!(p, SurroundProjection::Cylindrical);
    }
}
