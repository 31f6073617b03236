//! Publishing off the control loop's thread, as ros2_control's `realtime_tools::RealtimePublisher`
//! does: the loop fills a preallocated buffer and hands it to a worker thread, which builds and
//! publishes the messages. The loop never allocates, serialises or blocks for these outputs, and
//! when the worker is still busy with the previous buffer the new one is dropped (counted), never
//! queued. The worker runs at a lower scheduling priority (nice), so that on a loaded machine the
//! loop's own threads are served first.

use std::sync::mpsc::{sync_channel, Receiver, SyncSender, TrySendError};
use std::thread::JoinHandle;

pub struct Offload<T: Send + 'static> {
    full: Option<SyncSender<T>>,
    empty: Receiver<T>,
    thread: Option<JoinHandle<()>>,
    dropped: u64,
}

impl<T: Send + 'static> Offload<T> {
    /// A worker thread `name` running `work` on each buffer handed over; `buffers` are the
    /// preallocated buffers that circulate (two are enough: one filling, one publishing).
    pub fn start(
        name: &str,
        buffers: Vec<T>,
        mut work: impl FnMut(&T) + Send + 'static,
    ) -> std::io::Result<Offload<T>> {
        let n = buffers.len().max(1);
        let (full_tx, full_rx) = sync_channel::<T>(n);
        let (empty_tx, empty_rx) = sync_channel::<T>(n);
        for b in buffers {
            let _ = empty_tx.try_send(b);
        }
        let thread = std::thread::Builder::new()
            .name(name.into())
            .spawn(move || {
                lower_priority();
                for item in full_rx {
                    work(&item);
                    if empty_tx.send(item).is_err() {
                        break;
                    }
                }
            })?;
        Ok(Offload {
            full: Some(full_tx),
            empty: empty_rx,
            thread: Some(thread),
            dropped: 0,
        })
    }

    /// Fill a free buffer with `fill` and hand it to the worker. False (and nothing done) when
    /// no buffer is free, i.e. the worker has fallen behind.
    pub fn offer(&mut self, fill: impl FnOnce(&mut T)) -> bool {
        let Ok(mut b) = self.empty.try_recv() else {
            self.dropped += 1;
            return false;
        };
        fill(&mut b);
        match self.full.as_ref().map(|f| f.try_send(b)) {
            Some(Ok(())) => true,
            Some(Err(TrySendError::Full(_) | TrySendError::Disconnected(_))) | None => {
                self.dropped += 1;
                false
            }
        }
    }

    /// How many hand-overs were dropped because the worker was behind.
    pub fn dropped(&self) -> u64 {
        self.dropped
    }
}

impl<T: Send + 'static> Drop for Offload<T> {
    /// Publishes what was handed over, then stops the worker.
    fn drop(&mut self) {
        self.full.take();
        if let Some(t) = self.thread.take() {
            let _ = t.join();
        }
    }
}

#[cfg(target_os = "linux")]
fn lower_priority() {
    // SAFETY: gettid and setpriority take plain integers; PRIO_PROCESS with a thread id changes
    // only this thread's nice value on Linux.
    unsafe {
        let tid = libc::gettid();
        libc::setpriority(libc::PRIO_PROCESS, tid as libc::id_t, 5);
    }
}

#[cfg(not(target_os = "linux"))]
fn lower_priority() {}

#[cfg(test)]
mod tests {
    use super::*;
    use std::sync::{Arc, Mutex};

    #[test]
    fn hands_over_in_order_and_drops_when_behind() {
        let seen = Arc::new(Mutex::new(Vec::new()));
        let gate = Arc::new(Mutex::new(()));
        let hold = gate.lock().unwrap();
        let (s, g) = (seen.clone(), gate.clone());
        let mut off = Offload::start("test-offload", vec![0u32; 2], move |x: &u32| {
            let _wait = g.lock().unwrap();
            s.lock().unwrap().push(*x);
        })
        .unwrap();
        // The worker is held: two buffers go out, the third finds none free.
        assert!(off.offer(|b| *b = 1));
        assert!(off.offer(|b| *b = 2));
        // The worker may have taken buffer 1 and be blocked on the gate; either way no buffer
        // is free for a third.
        assert!(!off.offer(|b| *b = 3));
        assert_eq!(off.dropped(), 1);
        drop(hold);
        drop(off); // flushes and joins
        assert_eq!(*seen.lock().unwrap(), vec![1, 2]);
    }
}
