//! What every command-line program of the project (the `vesipair` binary and the
//! offline tools) shares and the library's lower layers do not need: the report of an
//! error, output paths checked before any work, and numbers written for people.

use std::error::Error;
use std::fmt::Write as _;
use std::path::{Path, PathBuf};

/// An output path that cannot be written.
#[derive(Debug, thiserror::Error)]
pub enum OutputError {
    #[error("{option} {}: {reason}", path.display())]
    Unwritable {
        option: String,
        path: PathBuf,
        reason: String,
    },
}

fn unwritable(option: &str, path: &Path, reason: impl ToString) -> OutputError {
    OutputError::Unwritable {
        option: option.to_string(),
        path: path.to_path_buf(),
        reason: reason.to_string(),
    }
}

/// Checks, before any work, that the file `path` given to `option` can be written: its
/// folder exists and takes new files, and the path is not a folder. An existing file is
/// opened for writing without being changed; a new one is created and removed again.
pub fn check_output_file(option: &str, path: &Path) -> Result<(), OutputError> {
    if path.is_dir() {
        return Err(unwritable(option, path, "is a directory, not a file"));
    }
    let parent = match path.parent() {
        Some(p) if !p.as_os_str().is_empty() => p,
        _ => Path::new("."),
    };
    if !parent.is_dir() {
        return Err(unwritable(
            option,
            path,
            format!("the folder {} does not exist", parent.display()),
        ));
    }
    if path.exists() {
        return std::fs::OpenOptions::new()
            .append(true)
            .open(path)
            .map(drop)
            .map_err(|e| unwritable(option, path, format!("cannot be written ({e})")));
    }
    std::fs::OpenOptions::new()
        .write(true)
        .create_new(true)
        .open(path)
        .map_err(|e| unwritable(option, path, format!("cannot be created ({e})")))?;
    std::fs::remove_file(path).map_err(|e| unwritable(option, path, e))
}

/// [`check_output_file`] for an optional output.
pub fn check_optional_output(option: &str, path: Option<&Path>) -> Result<(), OutputError> {
    path.map_or(Ok(()), |p| check_output_file(option, p))
}

/// Checks, before any work, that the folder `dir` given to `option` exists or can be
/// created, and takes new files.
pub fn check_output_dir(option: &str, dir: &Path) -> Result<(), OutputError> {
    if dir.exists() && !dir.is_dir() {
        return Err(unwritable(option, dir, "is a file, not a directory"));
    }
    std::fs::create_dir_all(dir)
        .map_err(|e| unwritable(option, dir, format!("cannot be created ({e})")))?;
    let probe = dir.join(format!(".vesipair-write-check-{}", std::process::id()));
    std::fs::write(&probe, b"")
        .map_err(|e| unwritable(option, dir, format!("takes no new files ({e})")))?;
    std::fs::remove_file(&probe).map_err(|e| unwritable(option, dir, e))
}

/// The text of an error for people: its message, then each cause whose text the
/// message before it does not already contain (errors that quote their source would
/// otherwise be said twice).
pub fn error_report(error: &(dyn Error + 'static)) -> String {
    let mut text = error.to_string();
    let mut last = text.clone();
    let mut source = error.source();
    while let Some(cause) = source {
        let message = cause.to_string();
        if !last.contains(&message) {
            let _ = write!(text, "\n  because: {message}");
        }
        last = message;
        source = cause.source();
    }
    text
}

/// Prints `error` on stderr as [`error_report`] does, after `error: `.
pub fn print_error(error: &(dyn Error + 'static)) {
    eprintln!("error: {}", error_report(error));
}

/// `x` for people: four significant digits without trailing zeros between 10⁻³ and 10⁶
/// (`-3.999999999999998` → `-4`), three in scientific notation outside (`8.42e-17`), and
/// `0` for zero.
pub fn number(x: f64) -> String {
    if !x.is_finite() {
        return x.to_string();
    }
    if x == 0.0 {
        return "0".into();
    }
    let magnitude = x.abs();
    if (1e-3..1e6).contains(&magnitude) {
        let decimals = (3 - magnitude.log10().floor() as i32).max(0) as usize;
        let text = format!("{x:.decimals$}");
        let text = if text.contains('.') {
            text.trim_end_matches('0').trim_end_matches('.').to_string()
        } else {
            text
        };
        if text == "-0" {
            "0".into()
        } else {
            text
        }
    } else {
        let text = format!("{x:.2e}");
        // 8.40e-17 → 8.4e-17
        match text.split_once('e') {
            Some((mantissa, exponent)) if mantissa.contains('.') => {
                let m = mantissa.trim_end_matches('0').trim_end_matches('.');
                format!("{m}e{exponent}")
            }
            _ => text,
        }
    }
}

/// `n` with the noun in the singular or plural: `1 pair`, `2 pairs`.
pub fn count(n: usize, singular: &str, plural: &str) -> String {
    format!("{n} {}", if n == 1 { singular } else { plural })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn numbers_are_written_at_sensible_precision() {
        for (x, text) in [
            (-3.999999999999998, "-4"),
            (0.00000000000000008423, "8.42e-17"),
            (120.0, "120"),
            (0.5, "0.5"),
            (1.03456789, "1.035"),
            (0.0012346, "0.001235"),
            (123456.7, "123457"),
            (2.5e7, "2.5e7"),
            (0.0, "0"),
            (-1e-20, "-1e-20"),
        ] {
            assert_eq!(number(x), text, "{x}");
        }
        assert_eq!(count(1, "pair", "pairs"), "1 pair");
        assert_eq!(count(3, "pair", "pairs"), "3 pairs");
    }

    #[derive(Debug, thiserror::Error)]
    #[error("outer: {0}")]
    struct Quoting(#[source] std::io::Error);

    #[derive(Debug, thiserror::Error)]
    #[error("outer")]
    struct Wrapping(#[source] std::io::Error);

    #[test]
    fn a_cause_the_message_already_quotes_is_not_repeated() {
        let io = || std::io::Error::other("disk full");
        assert_eq!(error_report(&Quoting(io())), "outer: disk full");
        assert_eq!(error_report(&Wrapping(io())), "outer\n  because: disk full");
    }

    #[test]
    fn output_paths_are_checked_without_leaving_files() {
        let dir = std::env::temp_dir().join(format!("vesipair-cli-{}", std::process::id()));
        std::fs::create_dir_all(&dir).expect("temp dir");
        let file = dir.join("out.json");
        check_output_file("--json", &file).expect("writable");
        assert!(!file.exists(), "the check leaves no file behind");
        let e = check_output_file("--json", &dir.join("missing/out.json")).expect_err("no dir");
        assert!(e.to_string().contains("does not exist"), "{e}");
        let e = check_output_file("--json", &dir).expect_err("a directory");
        assert!(e.to_string().contains("is a directory"), "{e}");
        check_output_dir("--cache-dir", &dir.join("cache/sub")).expect("created");
        std::fs::remove_dir_all(&dir).expect("clean up");
    }
}
