//! What a long (soak) run of the viewer measured: resident memory from `/proc/self/status`,
//! wgpu's allocator report, the GPU errors and the error/warning log messages seen, and the
//! device losses survived. [`RunReport`] is plain data; the command line writes it as JSON.

use std::sync::atomic::{AtomicBool, AtomicU64, Ordering};
use std::sync::Mutex;

/// How many messages of each kind are kept verbatim; the rest are only counted.
pub const KEPT_MESSAGES: usize = 8;

/// Memory at one point of the run.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct MemorySample {
    /// Frames presented when it was taken.
    pub frame: u64,
    /// Resident set size (`VmRSS`) in bytes; `None` where `/proc/self/status` is unavailable.
    pub rss_bytes: Option<u64>,
    /// Peak resident set size so far (`VmHWM`) in bytes.
    pub peak_rss_bytes: Option<u64>,
    /// wgpu's allocator totals; `None` where the backend keeps no report (GL, or a Vulkan
    /// device that does not sub-allocate).
    pub allocator: Option<AllocatorTotals>,
}

/// The totals of `wgpu::Device::generate_allocator_report`.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct AllocatorTotals {
    /// Bytes in live allocations.
    pub allocated_bytes: u64,
    /// Bytes of the memory blocks they are carved from, free space included.
    pub reserved_bytes: u64,
    /// Live allocations.
    pub allocations: usize,
    /// Memory blocks.
    pub blocks: usize,
}

impl AllocatorTotals {
    /// The totals of `device`'s allocator, if its backend reports one.
    pub fn of(device: &wgpu::Device) -> Option<Self> {
        device.generate_allocator_report().map(|r| Self {
            allocated_bytes: r.total_allocated_bytes,
            reserved_bytes: r.total_reserved_bytes,
            allocations: r.allocations.len(),
            blocks: r.blocks.len(),
        })
    }
}

/// A device loss the viewer survived.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct DeviceLoss {
    /// Frames presented before the loss was noticed.
    pub frame: u64,
    /// wgpu's reason and message.
    pub reason: String,
}

impl DeviceLoss {
    /// The panel's and the command line's line for it.
    pub fn note(&self) -> String {
        format!(
            "device lost at frame {} ({}), recreated",
            self.frame, self.reason
        )
    }
}

/// Messages of one kind: how many, and the first [`KEPT_MESSAGES`] of them.
#[derive(Clone, Debug, Default, PartialEq, Eq)]
pub struct Messages {
    /// How many were seen.
    pub count: u64,
    /// The first ones, each on one line.
    pub first: Vec<String>,
}

impl Messages {
    /// Counts `message`, keeping it if it is among the first.
    pub fn push(&mut self, message: &str) {
        self.count += 1;
        if self.first.len() < KEPT_MESSAGES {
            self.first
                .push(message.split_whitespace().collect::<Vec<_>>().join(" "));
        }
    }
}

/// What a run measured.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct RunReport {
    /// Adapter name (of the last device, after a loss).
    pub adapter: String,
    /// Backend name.
    pub backend: String,
    /// Frames presented, those at a stale size while a resize was pending included.
    pub frames: u64,
    /// Window resizes the script asked for and the window took.
    pub resizes: u32,
    /// Wall time from the window's opening to the last frame, in seconds.
    pub elapsed_s: f64,
    /// Memory after frame 100 (absent in shorter runs).
    pub at_frame_100: Option<MemorySample>,
    /// Memory after the last frame.
    pub at_end: Option<MemorySample>,
    /// wgpu errors no error scope caught (validation, out of memory, internal).
    pub gpu_errors: Messages,
    /// Error-level log records (wgpu, naga, winit, ...), where [`install_log_counter`] runs.
    pub log_errors: Messages,
    /// Warning-level log records.
    pub log_warnings: Messages,
    /// Whether the log records were counted at all (another logger may have been installed).
    pub log_counted: bool,
    /// The device losses survived, in order.
    pub device_losses: Vec<DeviceLoss>,
}

impl RunReport {
    /// GPU errors and error-level log records together.
    pub fn error_count(&self) -> u64 {
        self.gpu_errors.count + self.log_errors.count
    }
}

/// `VmRSS` and `VmHWM` of this process in bytes, from `/proc/self/status` (Linux).
pub fn resident_memory() -> (Option<u64>, Option<u64>) {
    let Ok(status) = std::fs::read_to_string("/proc/self/status") else {
        return (None, None);
    };
    parse_status(&status)
}

/// The `VmRSS` and `VmHWM` lines of a `/proc/<pid>/status` text, in bytes.
fn parse_status(status: &str) -> (Option<u64>, Option<u64>) {
    let field = |name: &str| {
        status.lines().find_map(|line| {
            let rest = line.strip_prefix(name)?.strip_prefix(':')?;
            let kib: u64 = rest.trim().strip_suffix("kB")?.trim().parse().ok()?;
            Some(kib * 1024)
        })
    };
    (field("VmRSS"), field("VmHWM"))
}

/// Takes a [`MemorySample`] now.
pub fn sample(frame: u64, device: &wgpu::Device) -> MemorySample {
    let (rss_bytes, peak_rss_bytes) = resident_memory();
    MemorySample {
        frame,
        rss_bytes,
        peak_rss_bytes,
        allocator: AllocatorTotals::of(device),
    }
}

/// Counts error and warning log records for the run report.
struct LogCounter;

static LOG_INSTALLED: AtomicBool = AtomicBool::new(false);
static LOG_ERRORS: Mutex<Messages> = Mutex::new(Messages {
    count: 0,
    first: Vec::new(),
});
static LOG_WARNINGS: Mutex<Messages> = Mutex::new(Messages {
    count: 0,
    first: Vec::new(),
});
/// Records seen, to tell a silent run from one whose logger never got anything.
static LOG_RECORDS: AtomicU64 = AtomicU64::new(0);

impl log::Log for LogCounter {
    fn enabled(&self, metadata: &log::Metadata<'_>) -> bool {
        metadata.level() <= log::Level::Warn
    }

    fn log(&self, record: &log::Record<'_>) {
        if !self.enabled(record.metadata()) {
            return;
        }
        LOG_RECORDS.fetch_add(1, Ordering::Relaxed);
        let text = format!("{}: {}", record.target(), record.args());
        let slot = if record.level() == log::Level::Error {
            &LOG_ERRORS
        } else {
            &LOG_WARNINGS
        };
        if let Ok(mut messages) = slot.lock() {
            messages.push(&text);
        }
    }

    fn flush(&self) {}
}

/// Installs the process's logger as a counter of error and warning records (wgpu's
/// validation and driver messages arrive as such), unless another logger is already set.
/// Returns whether the counter is in place. For programs (the command line), not libraries.
pub fn install_log_counter() -> bool {
    static COUNTER: LogCounter = LogCounter;
    if LOG_INSTALLED.load(Ordering::Acquire) {
        return true;
    }
    if log::set_logger(&COUNTER).is_ok() {
        log::set_max_level(log::LevelFilter::Warn);
        LOG_INSTALLED.store(true, Ordering::Release);
        return true;
    }
    false
}

/// The log records counted so far: errors, warnings, and whether the counter is installed.
pub(crate) fn log_messages() -> (Messages, Messages, bool) {
    let get = |slot: &Mutex<Messages>| slot.lock().map(|m| m.clone()).unwrap_or_default();
    (
        get(&LOG_ERRORS),
        get(&LOG_WARNINGS),
        LOG_INSTALLED.load(Ordering::Acquire),
    )
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn status_lines_are_read_in_bytes() {
        let status = "Name:\tglossy\nVmPeak:\t  900 kB\nVmHWM:\t  81234 kB\nVmRSS:\t   70000 kB\n";
        assert_eq!(
            parse_status(status),
            (Some(70_000 * 1024), Some(81_234 * 1024))
        );
        assert_eq!(parse_status("VmRSS: lots\n"), (None, None));
        // This process has a status file on Linux, and its peak is at least its current size.
        if let (Some(rss), Some(peak)) = resident_memory() {
            assert!(rss > 0 && peak >= rss, "rss {rss}, peak {peak}");
        }
    }

    #[test]
    fn messages_keep_the_first_few_on_one_line() {
        let mut m = Messages::default();
        for i in 0..20 {
            m.push(&format!("error {i}\n  detail"));
        }
        assert_eq!(m.count, 20);
        assert_eq!(m.first.len(), KEPT_MESSAGES);
        assert_eq!(m.first[0], "error 0 detail");
    }

    #[test]
    fn loss_note_names_the_frame() {
        let loss = DeviceLoss {
            frame: 7,
            reason: "destroyed".into(),
        };
        assert_eq!(loss.note(), "device lost at frame 7 (destroyed), recreated");
    }
}
