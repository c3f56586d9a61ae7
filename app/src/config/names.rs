//! Enums a user spells by name (config values, command-line flags, report keys): one list of
//! `variant => "name"` per enum gives its `name`, `from_name`, `ALL`, `Display`, `FromStr` and
//! clap's `ValueEnum`, instead of a hand-written pair of matches each. Serde spells them the same,
//! as a test checks.

/// Implements the names of a fieldless enum: `named!(Kind { A => "a", B => "b" });`.
#[macro_export]
macro_rules! named {
    ($ty:ident { $($variant:ident => $name:literal),+ $(,)? }) => {
        impl $ty {
            /// Every value, in declaration order.
            pub const ALL: &'static [$ty] = &[$($ty::$variant),+];

            /// The name configs, flags and reports spell it by.
            pub fn name(self) -> &'static str {
                match self {
                    $($ty::$variant => $name,)+
                }
            }

            /// The value spelled `s`.
            pub fn from_name(s: &str) -> Option<$ty> {
                match s {
                    $($name => Some($ty::$variant),)+
                    _ => None,
                }
            }

            /// Every name, as a list for messages: `a, b or c`.
            pub fn names() -> String {
                let names: Vec<&str> = Self::ALL.iter().map(|v| v.name()).collect();
                match names.split_last() {
                    Some((last, [])) => last.to_string(),
                    Some((last, rest)) => format!("{} or {last}", rest.join(", ")),
                    None => String::new(),
                }
            }
        }

        impl std::fmt::Display for $ty {
            fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
                f.write_str(self.name())
            }
        }

        impl std::str::FromStr for $ty {
            type Err = String;
            fn from_str(s: &str) -> Result<Self, String> {
                $ty::from_name(s).ok_or_else(|| {
                    format!("unknown {} {s:?} ({})", stringify!($ty), $ty::names())
                })
            }
        }

        impl clap::ValueEnum for $ty {
            fn value_variants<'a>() -> &'a [Self] {
                Self::ALL
            }
            fn to_possible_value(&self) -> Option<clap::builder::PossibleValue> {
                Some(clap::builder::PossibleValue::new(self.name()))
            }
        }
    };
}

#[cfg(test)]
mod tests {
    use crate::config::*;

    /// Serde's spelling of `v` (as a TOML value).
    fn serde_name<T: serde::Serialize>(v: T) -> String {
        #[derive(serde::Serialize)]
        struct W<T> {
            v: T,
        }
        let t = toml::to_string(&W { v }).unwrap();
        t.trim()
            .trim_start_matches("v = ")
            .trim_matches('"')
            .to_string()
    }

    #[test]
    fn names_are_serdes_and_read_back() {
        fn check<T: Copy + serde::Serialize + std::fmt::Debug + PartialEq>(
            all: &[T],
            name: fn(T) -> &'static str,
            from: fn(&str) -> Option<T>,
        ) {
            for &v in all {
                assert_eq!(serde_name(v), name(v), "{v:?}");
                assert_eq!(from(name(v)), Some(v));
            }
        }
        check(
            RssWeighting::ALL,
            RssWeighting::name,
            RssWeighting::from_name,
        );
        check(LoopMethod::ALL, LoopMethod::name, LoopMethod::from_name);
        check(
            StartProtocol::ALL,
            StartProtocol::name,
            StartProtocol::from_name,
        );
        check(Unanchored::ALL, Unanchored::name, Unanchored::from_name);
        check(
            MotionSource::ALL,
            MotionSource::name,
            MotionSource::from_name,
        );
        check(ModelWindow::ALL, ModelWindow::name, ModelWindow::from_name);
        check(EdgeGroup::ALL, EdgeGroup::name, EdgeGroup::from_name);
        assert_eq!(StartProtocol::names(), "auto, common, anchored or unknown");
        assert!("commn"
            .parse::<StartProtocol>()
            .unwrap_err()
            .contains("auto, common, anchored or unknown"));
    }
}
