//! Enums a user spells by name (config values, command-line flags, report keys): the backend's
//! `rfslam_graph::names!` gives each its `name`, `from_name`, `ALL`, `Display` and `FromStr` from one
//! list of `variant => "name"`, and [`value_enum!`](crate::value_enum) its clap `ValueEnum`. Serde
//! spells them the same, as a test checks.

/// Implements clap's `ValueEnum` for an enum named by `rfslam_graph::names!`, so a flag takes the
/// same names a config does: `value_enum!(Kind);`.
#[macro_export]
macro_rules! value_enum {
    ($ty:ident) => {
        impl clap::ValueEnum for $ty {
            fn value_variants<'a>() -> &'a [Self] {
                &Self::ALL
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
            &RssWeighting::ALL,
            RssWeighting::name,
            RssWeighting::from_name,
        );
        check(&LoopMethod::ALL, LoopMethod::name, LoopMethod::from_name);
        check(
            &StartProtocol::ALL,
            StartProtocol::name,
            StartProtocol::from_name,
        );
        check(&Unanchored::ALL, Unanchored::name, Unanchored::from_name);
        check(
            &MotionSource::ALL,
            MotionSource::name,
            MotionSource::from_name,
        );
        check(&ModelWindow::ALL, ModelWindow::name, ModelWindow::from_name);
        check(&EdgeGroup::ALL, EdgeGroup::name, EdgeGroup::from_name);
        assert!("commn"
            .parse::<StartProtocol>()
            .unwrap_err()
            .contains("auto, common, anchored, unknown"));
    }
}
