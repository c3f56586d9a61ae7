//! The backends compiled into this build, by name: the one place that knows every backend, so the
//! [`crate::Backend`] trait's module names none of them.
use crate::error::{Error, Result};
use crate::optimizers::{Backend, RustBackend};

/// The backend called `name` (`rust`, or `ceres` with the `ceres` feature).
pub fn by_name(name: &str) -> Result<Box<dyn Backend>> {
    match name {
        "rust" => Ok(Box::new(RustBackend)),
        #[cfg(feature = "ceres")]
        "ceres" => Ok(Box::new(crate::ceres::CeresBackend)),
        #[cfg(not(feature = "ceres"))]
        "ceres" => Err(Error::Invalid(
            "this build has no Ceres backend: it was built without the `ceres` feature (which needs libceres-dev)".into(),
        )),
        other => Err(Error::Invalid(format!(
            "unknown backend {other:?} (available: {})",
            available().join(", ")
        ))),
    }
}

/// Names of the backends in this build, the default first.
pub fn available() -> Vec<&'static str> {
    let mut v = vec!["rust"];
    if cfg!(feature = "ceres") {
        v.insert(0, "ceres");
    }
    v
}
