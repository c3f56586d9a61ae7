//! One macro for the enums named on the command line, in configs and in reports: `name`, `from_name`,
//! `ALL`, `Display` and `FromStr` from one table of names, instead of a hand-written pair each.

/// `names!(Type, "what it is" { Variant => "name", ... })`: exported, so the application names its own
/// enums the same way.
#[macro_export]
macro_rules! names {
    ($ty:ident, $what:literal { $($variant:ident => $name:literal),+ $(,)? }) => {
        impl $ty {
            /// Every variant, in order.
            pub const ALL: [$ty; [$($name),+].len()] = [$($ty::$variant),+];

            /// Its name on the command line, in configs and in reports.
            pub fn name(self) -> &'static str {
                match self {
                    $($ty::$variant => $name),+
                }
            }

            /// The variant named `s`.
            pub fn from_name(s: &str) -> Option<Self> {
                Self::ALL.into_iter().find(|v| v.name() == s)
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
                Self::from_name(s).ok_or_else(|| {
                    format!(
                        "unknown {} {s:?} (one of {})",
                        $what,
                        [$($name),+].join(", ")
                    )
                })
            }
        }
    };
}
