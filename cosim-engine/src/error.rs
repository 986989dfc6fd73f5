//! The engine's errors, typed by what failed, each with the message a user
//! reads. A failure in something the engine called (a file, the zip or
//! XML reader, the loader) is kept as the source of a [`Error::Context`],
//! so a caller can walk the chain; [`Error::report`] (and `{:#}` through
//! `anyhow`) prints it joined by ": ".

/// What failed.
#[derive(Debug, thiserror::Error)]
pub enum Error {
    /// An FMU archive, its model description or its shared library cannot
    /// be used (not found, not a zip, no CS interface, a missing symbol…).
    #[error("{0}")]
    Fmu(String),
    /// A scenario (TOML or SSP), an endpoint or a parameter value is not
    /// valid, or does not fit the FMUs it names.
    #[error("{0}")]
    Scenario(String),
    /// The connections cannot be planned (a cycle of direct feedthrough).
    #[error("{0}")]
    Plan(String),
    /// An FMU call failed while the system was built or finished.
    #[error("{0}")]
    Call(String),
    /// Results cannot be written or read back.
    #[error("{0}")]
    Results(String),
    /// A file or folder operation failed.
    #[error(transparent)]
    Io(#[from] std::io::Error),
    /// An FMU or SSP archive is not a readable zip file.
    #[error(transparent)]
    Zip(#[from] zip::result::ZipError),
    /// An SSP description could not be written.
    #[error(transparent)]
    Xml(#[from] quick_xml::SeError),
    /// A text for the C side holds a NUL byte.
    #[error(transparent)]
    Nul(#[from] std::ffi::NulError),
    /// What was being done when the error below it happened.
    #[error("{context}")]
    Context {
        context: String,
        #[source]
        source: Box<dyn std::error::Error + Send + Sync + 'static>,
    },
}

/// The engine's results.
pub type Result<T, E = Error> = std::result::Result<T, E>;

impl Error {
    /// The message and every cause below it, joined by ": ".
    pub fn report(&self) -> String {
        let mut text = self.to_string();
        let mut cause = std::error::Error::source(self);
        while let Some(c) = cause {
            text.push_str(": ");
            text.push_str(&c.to_string());
            cause = c.source();
        }
        text
    }
}

/// `.context(…)` and `.with_context(|| …)` on any fallible result: the
/// error becomes the source of an [`Error::Context`].
pub(crate) trait Context<T> {
    fn context(self, context: impl Into<String>) -> Result<T>;
    fn with_context<S: Into<String>>(self, context: impl FnOnce() -> S) -> Result<T>;
}

impl<T, E: std::error::Error + Send + Sync + 'static> Context<T> for Result<T, E> {
    fn context(self, context: impl Into<String>) -> Result<T> {
        self.map_err(|e| Error::Context {
            context: context.into(),
            source: Box::new(e),
        })
    }

    fn with_context<S: Into<String>>(self, context: impl FnOnce() -> S) -> Result<T> {
        self.map_err(|e| Error::Context {
            context: context().into(),
            source: Box::new(e),
        })
    }
}

/// Return early with an error of the kind given: `fail!(Scenario, "…", …)`.
macro_rules! fail {
    ($kind:ident, $($arg:tt)*) => {
        return Err($crate::error::Error::$kind(format!($($arg)*)))
    };
}

/// An error of the kind given: `error!(Fmu, "…", …)`.
macro_rules! error {
    ($kind:ident, $($arg:tt)*) => {
        $crate::error::Error::$kind(format!($($arg)*))
    };
}

pub(crate) use {error, fail};

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_report_walks_the_chain() {
        let io: Result<()> = Err(std::io::Error::other("disk full")).context("writing results.csv");
        let e = Err::<(), _>(io.unwrap_err())
            .context("run example1-nn")
            .unwrap_err();
        assert_eq!(e.to_string(), "run example1-nn");
        assert_eq!(
            e.report(),
            "run example1-nn: writing results.csv: disk full"
        );
        assert_eq!(
            format!("{:#}", anyhow::Error::from(e)),
            "run example1-nn: writing results.csv: disk full"
        );
    }
}

/// A failure during the run, with everything needed to understand it.
#[derive(Debug)]
pub struct RunError {
    pub instance: String,
    pub call: &'static str,
    pub time: f64,
    pub problem: String,
    pub log: Vec<String>,
}

impl std::fmt::Display for RunError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(
            f,
            "instance {} failed in {} at t = {}: {}",
            self.instance, self.call, self.time, self.problem
        )?;
        if !self.log.is_empty() {
            write!(f, "\nlast messages of {}:", self.instance)?;
            for l in &self.log {
                write!(f, "\n  {l}")?;
            }
        }
        Ok(())
    }
}

impl std::error::Error for RunError {}
