//! A CPU wake-up latency request (Linux PM QoS, `/dev/cpu_dma_latency`) held while a node runs,
//! as cyclictest and other real-time tools hold it. Every hop of the DDS round trip wakes a
//! thread; on a CPU that went idle into a deep state (or, in a VM, a halted vCPU) that wake
//! costs tens of µs. With a request of 0 µs the kernel only uses idle states that exit at once
//! (polling), for as long as the file stays open: the request ends with the process.

use super::params::Range;
use std::fs::File;
use std::io::Write;

/// The device the kernel's PM QoS interface reads the request from.
pub const DEVICE: &str = "/dev/cpu_dma_latency";

/// The open request; dropping it (or exiting) withdraws it.
#[derive(Debug)]
pub struct CpuLatencyRequest {
    _file: File,
    pub max_us: i32,
}

/// Ask that no CPU take longer than `max_us` µs to wake. Needs write access to [`DEVICE`]
/// (root, or a udev rule granting it); the error names the device.
pub fn request(max_us: i32) -> Result<CpuLatencyRequest, String> {
    request_at(std::path::Path::new(DEVICE), max_us)
}

fn request_at(device: &std::path::Path, max_us: i32) -> Result<CpuLatencyRequest, String> {
    let d = device.display();
    let mut file = File::options()
        .write(true)
        .open(device)
        .map_err(|e| format!("cannot open {d}: {e}"))?;
    // The interface takes a native-endian s32 (µs).
    file.write_all(&max_us.to_ne_bytes())
        .map_err(|e| format!("cannot write {d}: {e}"))?;
    Ok(CpuLatencyRequest {
        _file: file,
        max_us,
    })
}

/// The parameter a real-time node declares for it: `cpu_dma_latency_us` ≥ 0 holds a request,
/// −1 leaves the system's idle states alone.
pub const PARAM: &str = "cpu_dma_latency_us";
/// Its description.
pub const DESCRIPTION: &str =
    "hold this CPU wake-up latency (µs, /dev/cpu_dma_latency) while running; -1: none";
/// Its range.
pub const RANGE: Option<Range> = Some(Range::Integer {
    min: -1,
    max: i32::MAX as i64,
});

/// Hold the request [`PARAM`] asks for (`max_us`; negative: none). A request the system
/// refuses is a warning, not an error: the node runs as well, only with slower wake-ups.
pub fn hold(max_us: i64) -> Option<CpuLatencyRequest> {
    if max_us < 0 {
        return None;
    }
    let max_us = i32::try_from(max_us).unwrap_or(i32::MAX);
    match request(max_us) {
        Ok(r) => {
            log::info!("holding a CPU wake-up latency request of {max_us} µs ({DEVICE}) while running (cpu_dma_latency_us:=-1 to leave idle states alone)");
            Some(r)
        }
        Err(e) => {
            log::warn!("parameter 'cpu_dma_latency_us': {e}; wake-ups from idle may add tens of µs to each cycle");
            None
        }
    }
}

/// The kernel's current target (the smallest request held), when the device can be read.
pub fn current_target_us() -> Option<i32> {
    use std::io::Read;
    let mut b = [0u8; 4];
    File::open(DEVICE).ok()?.read_exact(&mut b).ok()?;
    Some(i32::from_ne_bytes(b))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_refused_request_names_the_device() {
        let e = request_at(std::path::Path::new("/nonexistent/cpu_dma_latency"), 0).unwrap_err();
        assert!(
            e.contains("cannot open /nonexistent/cpu_dma_latency"),
            "{e}"
        );
        assert!(hold(-1).is_none(), "-1 asks for nothing");
    }

    /// Where the device is writable (Linux, as root: CI), a held request of 0 µs is the
    /// kernel's target whatever else is held (no request can be lower), and the one held
    /// says so.
    #[test]
    fn a_held_request_is_the_kernels_target() {
        let writable = File::options().write(true).open(DEVICE).is_ok();
        if !writable {
            eprintln!("{DEVICE} is not writable here (not Linux, or not root): nothing to hold");
            return;
        }
        let r = request(0).expect("writable device, request refused");
        assert_eq!(r.max_us, 0);
        assert_eq!(current_target_us(), Some(0));
    }
}
