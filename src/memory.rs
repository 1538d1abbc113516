//! Memory: the budget a bake must fit (`--max-memory`), sizes as users
//! write them (`8G`, `512M`), and what the process holds (resident set,
//! and its peak).
//!
//! Why: a bake that outgrows the machine is otherwise ended by the OOM
//! killer, with no message and outputs half-written. The budget defaults to
//! a share of what the OS says is available (a cgroup's limit included, as
//! CI and containers set one), and [`crate::estimate`] predicts a
//! bake's peak against it before anything is written.

use std::fmt;
use std::str::FromStr;

/// A number of bytes, parsed from `8G`, `512M`, `1.5GiB`, `750k` or a bare
/// byte count; units are binary (1K = 1024 bytes), as `free -h` shows them.
#[derive(Clone, Copy, Debug, PartialEq, Eq, PartialOrd, Ord)]
pub struct Bytes(pub u64);

/// The share of available memory the default budget takes: the rest is
/// left to the OS, its page cache and whatever else runs.
pub const DEFAULT_SHARE: f64 = 0.8;

/// A size that is not a number of bytes.
#[derive(Debug, thiserror::Error)]
#[error("{text:?} is not a memory size (examples: 8G, 512M, 1.5GiB, 300000000)")]
pub struct BytesError {
    text: String,
}

impl FromStr for Bytes {
    type Err = BytesError;

    fn from_str(s: &str) -> Result<Self, Self::Err> {
        let err = || BytesError { text: s.into() };
        let t = s.trim();
        let split = t
            .find(|c: char| !(c.is_ascii_digit() || c == '.'))
            .unwrap_or(t.len());
        let (num, unit) = t.split_at(split);
        let value: f64 = num.parse().map_err(|_| err())?;
        let unit = unit.trim().to_ascii_lowercase();
        let unit = unit
            .strip_suffix("ib")
            .or_else(|| unit.strip_suffix('b'))
            .unwrap_or(&unit);
        let scale: u64 = match unit {
            "" => 1,
            "k" => 1 << 10,
            "m" => 1 << 20,
            "g" => 1 << 30,
            "t" => 1 << 40,
            _ => return Err(err()),
        };
        let bytes = value * scale as f64;
        if !bytes.is_finite() || bytes < 1.0 || bytes > u64::MAX as f64 {
            return Err(err());
        }
        Ok(Bytes(bytes as u64))
    }
}

impl fmt::Display for Bytes {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        let b = self.0 as f64;
        const UNITS: [(&str, f64); 3] = [
            ("GiB", (1u64 << 30) as f64),
            ("MiB", (1u64 << 20) as f64),
            ("KiB", (1u64 << 10) as f64),
        ];
        for (name, size) in UNITS {
            if b >= size {
                return write!(f, "{:.2} {name}", b / size);
            }
        }
        write!(f, "{} bytes", self.0)
    }
}

/// The memory a bake may use, and where that number came from.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Budget {
    /// The limit.
    pub limit: Bytes,
    /// `--max-memory` (true) or the default share of available memory.
    pub explicit: bool,
}

impl Budget {
    /// [`DEFAULT_SHARE`] of the memory available now (the smaller of the
    /// machine's and its cgroup's), or `None` where the OS does not say.
    pub fn from_os() -> Option<Self> {
        let mut sys = sysinfo::System::new();
        sys.refresh_memory();
        let mut available = sys.available_memory();
        if let Some(c) = sys.cgroup_limits() {
            if c.total_memory > 0 {
                available = available.min(c.free_memory);
            }
        }
        (available > 0).then_some(Budget {
            limit: Bytes((available as f64 * DEFAULT_SHARE) as u64),
            explicit: false,
        })
    }

    /// A budget given by the user.
    pub fn explicit(limit: Bytes) -> Self {
        Budget {
            limit,
            explicit: true,
        }
    }
}

/// How much memory a bake may use. Default: [`MemoryLimit::Os`].
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum MemoryLimit {
    /// [`DEFAULT_SHARE`] of the memory available when the bake starts.
    #[default]
    Os,
    /// At most this much (`--max-memory`).
    Limit(Bytes),
    /// No check (`--max-memory none`).
    Unlimited,
}

impl MemoryLimit {
    /// The budget this limit gives now (`None`: no check).
    pub fn budget(&self) -> Option<Budget> {
        match self {
            MemoryLimit::Os => Budget::from_os(),
            MemoryLimit::Limit(b) => Some(Budget::explicit(*b)),
            MemoryLimit::Unlimited => None,
        }
    }
}

impl FromStr for MemoryLimit {
    type Err = BytesError;

    /// `none`, `auto` (the default share of available memory) or a size.
    fn from_str(s: &str) -> Result<Self, Self::Err> {
        match s.trim().to_ascii_lowercase().as_str() {
            "none" => Ok(MemoryLimit::Unlimited),
            "auto" => Ok(MemoryLimit::Os),
            _ => s.parse().map(MemoryLimit::Limit),
        }
    }
}

impl fmt::Display for Budget {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        if self.explicit {
            write!(f, "{} (the limit given)", self.limit)
        } else {
            write!(
                f,
                "{} ({:.0}% of the memory available)",
                self.limit,
                100.0 * DEFAULT_SHARE
            )
        }
    }
}

/// Gives the heap's free pages back to the OS (glibc's `malloc_trim`; a
/// no-op elsewhere). The pipeline calls it before it measures what an
/// object holds: memory the last stage freed but glibc kept would
/// otherwise count as held, though the next stage reuses it, and the
/// estimate would come out high (27% on sample-building's last object).
pub fn release_free_heap() {
    #[cfg(all(target_os = "linux", target_env = "gnu"))]
    // SAFETY: malloc_trim only returns free pages to the OS; it takes no
    // pointers and leaves every live allocation as it is.
    unsafe {
        libc::malloc_trim(0);
    }
}

/// The resident set of this process now, where the OS reports it (Linux).
pub fn resident() -> Option<Bytes> {
    proc_status_kib("VmRSS:").map(|k| Bytes(k * 1024))
}

/// The peak resident set of this process so far, where the OS reports it
/// (Linux: `VmHWM`, what `/usr/bin/time -v` prints as maximum resident set).
pub fn peak_resident() -> Option<Bytes> {
    proc_status_kib("VmHWM:").map(|k| Bytes(k * 1024))
}

fn proc_status_kib(key: &str) -> Option<u64> {
    let status = std::fs::read_to_string("/proc/self/status").ok()?;
    let line = status.lines().find(|l| l.starts_with(key))?;
    line[key.len()..]
        .trim()
        .strip_suffix("kB")?
        .trim()
        .parse()
        .ok()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn sizes_parse_in_binary_units() {
        let b = |s: &str| s.parse::<Bytes>().map(|b| b.0);
        assert_eq!(b("8G").unwrap(), 8 << 30);
        assert_eq!(b("512M").unwrap(), 512 << 20);
        assert_eq!(b("1.5GiB").unwrap(), 3 << 29);
        assert_eq!(b("750k").unwrap(), 750 << 10);
        assert_eq!(b(" 300000000 ").unwrap(), 300_000_000);
        assert_eq!(b("2 gb").unwrap(), 2 << 30);
        for bad in ["", "G", "-1G", "8X", "1..5G", "0", "nan", "1e400"] {
            assert!(b(bad).is_err(), "{bad:?} parsed");
        }
    }

    #[test]
    fn sizes_print_in_the_largest_unit() {
        assert_eq!(Bytes(3 << 29).to_string(), "1.50 GiB");
        assert_eq!(Bytes(512 << 20).to_string(), "512.00 MiB");
        assert_eq!(Bytes(100).to_string(), "100 bytes");
    }

    #[test]
    fn this_process_has_a_resident_set_on_linux() {
        if cfg!(target_os = "linux") {
            let (now, peak) = (resident().unwrap(), peak_resident().unwrap());
            assert!(now.0 > 0 && peak >= now, "{now} {peak}");
        }
    }
}
