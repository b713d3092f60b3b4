//! Bounds on what one run may ask for, checked before any work: a sweep's `--points` and a
//! time history's steps (`--duration` / `--dt`) by an estimate of the memory their results
//! need, so a mistyped `--points 1e9` is a clear error instead of an abort.

use crate::commands::UsageError;

/// At most this much result data (bytes) per run: 2 GiB.
pub const RESULT_LIMIT_BYTES: f64 = 2.0 * 1024.0 * 1024.0 * 1024.0;

/// Bytes kept per frequency point and channel: the complex value (16), its magnitude and
/// its phase (8 each), and the SVG plot's path text (about 24 per panel, two panels).
const FRF_BYTES_PER_CHANNEL: f64 = 32.0;
const PLOT_BYTES_PER_SAMPLE_AND_PANEL: f64 = 24.0;

fn human(bytes: f64) -> String {
    const UNITS: [&str; 7] = ["B", "KiB", "MiB", "GiB", "TiB", "PiB", "EiB"];
    let mut v = bytes;
    let mut u = 0;
    while v >= 1024.0 && u + 1 < UNITS.len() {
        v /= 1024.0;
        u += 1;
    }
    if u == 0 {
        format!("{v:.0} {}", UNITS[u])
    } else {
        format!("{v:.1} {}", UNITS[u])
    }
}

/// Parses a count such as `2000`, `2_000` or `2e4` (a whole number written in exponent form).
pub fn parse_count(s: &str) -> Result<usize, String> {
    let t = s.trim().replace('_', "");
    if let Ok(n) = t.parse::<u128>() {
        return usize::try_from(n).map_err(|_| format!("`{s}` is too large a number"));
    }
    match t.parse::<f64>() {
        Ok(v) if v.is_finite() && v >= 0.0 && v.fract() == 0.0 => {
            if v > usize::MAX as f64 {
                Err(format!("`{s}` is too large a number"))
            } else {
                Ok(v as usize)
            }
        }
        _ => Err(format!(
            "`{s}` is not a whole number (write e.g. 2000 or 2e3)"
        )),
    }
}

/// A frequency sweep of `points` points and `channels` channels (and a plot of them).
pub fn check_sweep(points: usize, channels: usize, plot: bool) -> Result<(), UsageError> {
    if points < 2 {
        return Err(UsageError(format!(
            "--points {points}: at least 2 points are needed"
        )));
    }
    let per_point = 16.0
        + channels as f64
            * (FRF_BYTES_PER_CHANNEL
                + if plot {
                    2.0 * PLOT_BYTES_PER_SAMPLE_AND_PANEL
                } else {
                    0.0
                });
    let need = points as f64 * per_point;
    if need > RESULT_LIMIT_BYTES {
        return Err(UsageError(format!(
            "--points {points}: {channels} channel(s) at {points} frequencies need about {} of memory, above the limit of {} of result data; give at most --points {}",
            human(need),
            human(RESULT_LIMIT_BYTES),
            (RESULT_LIMIT_BYTES / per_point).floor()
        )));
    }
    Ok(())
}

/// A time history: `duration / dt` steps of the time, the input, `outputs` model outputs and
/// `channels` chosen channels (and a plot of them). `given` says how the two were set, for
/// the message.
pub fn check_time(
    duration: f64,
    dt: f64,
    given: &str,
    outputs: usize,
    channels: usize,
    plot: bool,
) -> Result<(), UsageError> {
    if !(dt.is_finite() && dt > 0.0) {
        return Err(UsageError(format!(
            "--dt {dt}: the time step must be a finite number above 0 s"
        )));
    }
    if !(duration.is_finite() && duration > 0.0) {
        return Err(UsageError(format!(
            "--duration {duration}: the duration must be a finite number above 0 s"
        )));
    }
    let steps = (duration / dt).floor() + 1.0;
    let per_step = 8.0 * (2 + outputs + channels) as f64
        + if plot {
            channels as f64 * PLOT_BYTES_PER_SAMPLE_AND_PANEL
        } else {
            0.0
        };
    let need = steps * per_step;
    if need > RESULT_LIMIT_BYTES {
        return Err(UsageError(format!(
            "{given}: {steps:.3e} time steps of {} channel(s) need about {} of memory, above the limit of {} of result data; lengthen --dt or shorten --duration (at most {:.3e} steps)",
            channels,
            human(need),
            human(RESULT_LIMIT_BYTES),
            (RESULT_LIMIT_BYTES / per_step).floor()
        )));
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn counts_parse_in_plain_and_exponent_form() {
        assert_eq!(parse_count("2000"), Ok(2000));
        assert_eq!(parse_count("2_000"), Ok(2000));
        assert_eq!(parse_count("1e9"), Ok(1_000_000_000));
        assert_eq!(parse_count("18446744073709551615"), Ok(usize::MAX));
        assert!(parse_count("1e30").unwrap_err().contains("too large"));
        assert!(parse_count("99999999999999999999999")
            .unwrap_err()
            .contains("too large"));
        assert!(parse_count("2.5").unwrap_err().contains("whole number"));
        assert!(parse_count("many").unwrap_err().contains("whole number"));
    }

    #[test]
    fn the_limit_falls_between_a_large_and_a_huge_sweep() {
        assert!(check_sweep(2_000_000, 2, true).is_ok());
        let e = check_sweep(1_000_000_000, 1, false).unwrap_err().0;
        assert!(
            e.contains("--points 1000000000") && e.contains("GiB"),
            "{e}"
        );
        assert!(check_sweep(usize::MAX, 1, false).is_err());
        assert!(check_sweep(1, 1, false)
            .unwrap_err()
            .0
            .contains("at least 2"));
    }

    #[test]
    fn human_sizes() {
        assert_eq!(human(512.0), "512 B");
        assert_eq!(human(RESULT_LIMIT_BYTES), "2.0 GiB");
    }
}
