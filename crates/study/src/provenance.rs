//! How a results directory was made, recorded in its study.json under `provenance`
//! (docs/study.md section 2): the command line, the engine version and build, the
//! host, the threads the pool had, when it started and finished, and its wall and CPU
//! time. None of it is part of the study's identity.

use std::time::{Instant, SystemTime, UNIX_EPOCH};

/// What is known when a command starts.
#[derive(Clone, Debug)]
pub struct Provenance {
    /// The command line, program name first.
    pub command: Vec<String>,
    /// `git describe` of the checkout the binary was built from, if it was.
    pub build: Option<String>,
    started: SystemTime,
    clock: Instant,
    cpu_at_start: Option<f64>,
}

impl Provenance {
    /// The engine of this command: the version, and the build where known.
    pub fn engine(&self) -> String {
        match &self.build {
            Some(b) => format!("{} ({b})", stickslip_dynamics::VERSION),
            None => stickslip_dynamics::VERSION.to_string(),
        }
    }

    /// Starts the record now.
    pub fn start(command: Vec<String>, build: Option<String>) -> Provenance {
        Provenance {
            command,
            build,
            started: SystemTime::now(),
            clock: Instant::now(),
            cpu_at_start: cpu_time_s(),
        }
    }

    /// The record at the end of a command that ran on `threads` threads.
    pub fn finish(&self, threads: usize) -> serde_json::Value {
        serde_json::json!({
            "command": self.command,
            "engine_version": stickslip_dynamics::VERSION,
            "build": self.build,
            "host": host(),
            "threads": threads,
            "started": utc(self.started),
            "finished": utc(SystemTime::now()),
            "wall_time_s": self.clock.elapsed().as_secs_f64(),
            "cpu_time_s": cpu_time_s().zip(self.cpu_at_start).map(|(now, then)| now - then),
        })
    }
}

/// The provenance of a results directory's study.json, in words, or `None` when it has
/// none (an older version's, or a library caller's).
pub fn describe(study: &serde_json::Value) -> Option<String> {
    let p = study.get("provenance")?;
    let text = |key: &str| p.get(key).and_then(|v| v.as_str()).unwrap_or("?").to_string();
    let number = |key: &str| p.get(key).and_then(|v| v.as_f64());
    let command: Vec<&str> = p.get("command")?.as_array()?.iter().filter_map(|a| a.as_str()).collect();
    let build = p.get("build").and_then(|b| b.as_str()).map_or(String::new(), |b| format!(" (build {b})"));
    let cpu = number("cpu_time_s").map_or("unknown".to_string(), |c| format!("{c:.2} s"));
    Some(format!(
        "made by: stickslip {}{build}\ncommand: {}\nhost: {}, {} thread(s)\nstarted {}, finished {}\nwall time {:.2} s, CPU time {cpu}\n",
        text("engine_version"),
        command.join(" "),
        text("host"),
        number("threads").unwrap_or(0.0),
        text("started"),
        text("finished"),
        number("wall_time_s").unwrap_or(f64::NAN),
    ))
}

/// The machine's host name (Linux: /proc/sys/kernel/hostname), if it can be read.
fn host() -> Option<String> {
    std::fs::read_to_string("/proc/sys/kernel/hostname")
        .ok()
        .or_else(|| std::env::var("HOSTNAME").ok())
        .map(|h| h.trim().to_string())
        .filter(|h| !h.is_empty())
}

/// User plus system CPU time of this process and all its threads so far, s (Linux:
/// /proc/self/stat, fields 14 and 15, in clock ticks of 1/100 s, USER_HZ on every Linux
/// architecture we build for); `None` elsewhere.
fn cpu_time_s() -> Option<f64> {
    let stat = std::fs::read_to_string("/proc/self/stat").ok()?;
    // The command name (field 2) is in parentheses and may hold spaces: count after it.
    let rest = &stat[stat.rfind(')')? + 2..];
    let fields: Vec<&str> = rest.split_whitespace().collect();
    let (utime, stime): (f64, f64) = (fields.get(11)?.parse().ok()?, fields.get(12)?.parse().ok()?);
    Some((utime + stime) / 100.0)
}

/// `t` as an RFC 3339 UTC time to the millisecond, `2026-12-15T03:57:03.123Z`.
pub fn utc(t: SystemTime) -> String {
    let since = t.duration_since(UNIX_EPOCH).unwrap_or_default();
    let (secs, millis) = (since.as_secs(), since.subsec_millis());
    let (days, rem) = ((secs / 86_400) as i64, secs % 86_400);
    // Howard Hinnant's civil_from_days.
    let z = days + 719_468;
    let era = z.div_euclid(146_097);
    let doe = z - era * 146_097;
    let yoe = (doe - doe / 1460 + doe / 36_524 - doe / 146_096) / 365;
    let doy = doe - (365 * yoe + yoe / 4 - yoe / 100);
    let mp = (5 * doy + 2) / 153;
    let day = doy - (153 * mp + 2) / 5 + 1;
    let month = if mp < 10 { mp + 3 } else { mp - 9 };
    let year = yoe + era * 400 + i64::from(month <= 2);
    format!(
        "{year:04}-{month:02}-{day:02}T{:02}:{:02}:{:02}.{millis:03}Z",
        rem / 3600,
        rem % 3600 / 60,
        rem % 60
    )
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::time::Duration;

    #[test]
    fn utc_times_are_rfc_3339() {
        assert_eq!(utc(UNIX_EPOCH), "1970-01-01T00:00:00.000Z");
        // 2026-12-15 03:57:03.250 UTC = 1797307023.25 s after the epoch.
        assert_eq!(utc(UNIX_EPOCH + Duration::from_millis(1_797_307_023_250)), "2026-12-15T03:57:03.250Z");
        // A leap day.
        assert_eq!(utc(UNIX_EPOCH + Duration::from_secs(951_782_400)), "2000-02-29T00:00:00.000Z");
    }

    #[test]
    fn the_record_has_every_field() {
        let p = Provenance::start(vec!["stickslip".into(), "run".into()], Some("v0.1.0-3-gabc".into()));
        let v = p.finish(2);
        for key in
            ["command", "engine_version", "build", "host", "threads", "started", "finished", "wall_time_s"]
        {
            assert!(v.get(key).is_some(), "{key}");
        }
        assert_eq!(v["threads"], 2);
        assert!(v["wall_time_s"].as_f64().unwrap() >= 0.0);
        if cfg!(target_os = "linux") {
            assert!(v["cpu_time_s"].as_f64().unwrap() >= 0.0);
        }
    }
}
