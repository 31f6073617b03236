//! A CPU wake-up latency request (Linux PM QoS, `/dev/cpu_dma_latency`) held while a node runs,
//! as cyclictest and other real-time tools hold it. Every hop of the DDS round trip wakes a
//! thread; on a CPU that went idle into a deep state (or, in a VM, a halted vCPU) that wake
//! costs tens of µs. With a request of 0 µs the kernel only uses idle states that exit at once
//! (polling), for as long as the file stays open: the request ends with the process.

use super::params::{ParamDecls, ParamValues};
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
    let mut file = File::options()
        .write(true)
        .open(DEVICE)
        .map_err(|e| format!("cannot open {DEVICE}: {e}"))?;
    // The interface takes a native-endian s32 (µs).
    file.write_all(&max_us.to_ne_bytes())
        .map_err(|e| format!("cannot write {DEVICE}: {e}"))?;
    Ok(CpuLatencyRequest {
        _file: file,
        max_us,
    })
}

/// The parameter both nodes declare: `cpu_dma_latency_us` ≥ 0 holds a request, −1 leaves the
/// system's idle states alone.
pub const PARAM: &str = "cpu_dma_latency_us";

/// Declare [`PARAM`] (default 0).
pub fn declare(d: ParamDecls) -> ParamDecls {
    d.int(
        PARAM,
        0,
        "hold a CPU wake-up latency request of this many µs (Linux /dev/cpu_dma_latency, as cyclictest does) while running; -1: leave the system's idle states alone",
    )
    .range_i64(-1, i32::MAX as i64)
}

/// Hold the request [`PARAM`] asks for, if any. A request the system refuses is a warning,
/// not an error: the node runs as well, only with slower wake-ups.
pub fn hold(p: &ParamValues) -> Result<Option<CpuLatencyRequest>, String> {
    let max_us = p.i64(PARAM).map_err(|e| e.to_string())?;
    if max_us < 0 {
        return Ok(None);
    }
    let max_us = i32::try_from(max_us).unwrap_or(i32::MAX);
    Ok(match request(max_us) {
        Ok(r) => {
            log::info!("holding a CPU wake-up latency request of {max_us} µs ({DEVICE}) while running (cpu_dma_latency_us:=-1 to leave idle states alone)");
            Some(r)
        }
        Err(e) => {
            log::warn!("parameter 'cpu_dma_latency_us': {e}; wake-ups from idle may add tens of µs to each cycle");
            None
        }
    })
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
    fn a_request_is_in_force_while_held_or_the_error_names_the_device() {
        match request(0) {
            // The target is the smallest request of all holders: 0 while this one is held.
            Ok(r) => {
                if let Some(t) = current_target_us() {
                    assert_eq!(t, 0);
                }
                assert_eq!(r.max_us, 0);
            }
            Err(e) => assert!(e.contains(DEVICE), "{e}"),
        }
    }
}
