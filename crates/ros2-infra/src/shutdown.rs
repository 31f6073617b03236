//! Shutdown on SIGINT / SIGTERM.
//!
//! Why it matters: a DDS participant that exits without cleanup stays in
//! every peer's graph until its lease expires (tens of seconds). The
//! pattern for a node `main`:
//!
//! ```ignore
//! let rt = tokio::runtime::Builder::new_current_thread().enable_all().build()?;
//! rt.block_on(async {
//!     let mut node = RosNode::new(&args, "ctl", "/", decls, None)?;
//!     let pubs = ...; let subs = ...;
//!     node.start_spinner()?;
//!     tokio::select! {
//!         sig = shutdown::shutdown_signal() => log::info!("{sig:?}, shutting down"),
//!         r = run(&pubs, &subs) => r?,
//!     }
//!     drop((pubs, subs));   // endpoints first: they hold the participant
//!     node.shutdown();      // stop spinner, leave the graph, drop the participant
//!     Ok(())
//! })
//! // then return from main: exit code 0
//! ```

use std::io;

/// Which signal asked us to stop.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum ShutdownSignal {
    Interrupt,
    Terminate,
}

/// Resolves on the first SIGINT or SIGTERM. Needs a tokio runtime with I/O
/// enabled (`enable_all()`/`enable_io()`). Installing the handlers replaces
/// the default action (terminate), so the caller gets to clean up.
pub async fn shutdown_signal() -> io::Result<ShutdownSignal> {
    use tokio::signal::unix::{signal, SignalKind};
    let mut int = signal(SignalKind::interrupt())?;
    let mut term = signal(SignalKind::terminate())?;
    Ok(tokio::select! {
        _ = int.recv() => ShutdownSignal::Interrupt,
        _ = term.recv() => ShutdownSignal::Terminate,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn resolves_on_sigterm() {
        let rt = tokio::runtime::Builder::new_current_thread()
            .enable_all()
            .build()
            .unwrap();
        let got = rt.block_on(async {
            let waiter = tokio::spawn(shutdown_signal());
            // Let the handlers be installed before raising.
            tokio::time::sleep(std::time::Duration::from_millis(50)).await;
            // std has no kill(2); the `kill` utility signals our own pid.
            std::process::Command::new("kill")
                .args(["-TERM", &std::process::id().to_string()])
                .status()
                .unwrap();
            waiter.await.unwrap().unwrap()
        });
        assert_eq!(got, ShutdownSignal::Terminate);
    }
}
