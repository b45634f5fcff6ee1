//! Recorders on a worker thread, so that formatting, compression and file writes overlap the
//! simulation instead of adding to it.
//!
//! The simulation thread copies each frame (a few hundred bytes) into a bounded queue and
//! goes on; the worker owns the recorders and calls them in the same order, so the files are
//! identical to those written in the foreground. The queue bound keeps memory flat: when
//! the worker falls behind, the simulation waits.
//!
//! Errors: a failure of a recorder on the worker is reported by the next call on this side
//! (at most a queue's length of frames later); [`begin`](BackgroundRecorders::begin),
//! [`transmissibility`](BackgroundRecorders::transmissibility) and
//! [`finish`](BackgroundRecorders::finish) wait for the worker and report its result.

use std::path::PathBuf;
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::mpsc::{Receiver, SyncSender, sync_channel};
use std::sync::{Arc, Mutex};
use std::thread::JoinHandle;

use crate::{
    Frame, RecordError, Recorder, Recorders, RunMeta, RunStatus, SpectraRecord,
    TransmissibilityRecord,
};

/// Frames that may wait in the queue (about 1 s of a 1 kHz recording, < 1 MB).
pub const QUEUE_FRAMES: usize = 1024;

type Reply<T> = SyncSender<Result<T, RecordError>>;

enum Message {
    Begin(Box<RunMeta>, Reply<()>),
    Frame(Box<Frame>),
    Transmissibility(Box<TransmissibilityRecord>, Reply<()>),
    Spectra(Box<SpectraRecord>, Reply<()>),
    Finish(RunStatus, Reply<Vec<PathBuf>>),
}

/// [`Recorders`] driven from a worker thread, with the same calls.
pub struct BackgroundRecorders {
    tx: SyncSender<Message>,
    failed: Arc<AtomicBool>,
    error: Arc<Mutex<Option<RecordError>>>,
    worker: Option<JoinHandle<()>>,
}

fn gone() -> RecordError {
    RecordError::Encode("the recording thread stopped unexpectedly".into())
}

impl BackgroundRecorders {
    /// Moves `recorders` onto a new worker thread.
    pub fn spawn(recorders: Recorders) -> Result<Self, RecordError> {
        let (tx, rx) = sync_channel(QUEUE_FRAMES);
        let failed = Arc::new(AtomicBool::new(false));
        let error = Arc::new(Mutex::new(None));
        let (f, e) = (failed.clone(), error.clone());
        let worker = std::thread::Builder::new()
            .name("mvis-record".into())
            .spawn(move || work(recorders, &rx, &f, &e))
            .map_err(|e| RecordError::Encode(format!("cannot start the recording thread: {e}")))?;
        Ok(Self {
            tx,
            failed,
            error,
            worker: Some(worker),
        })
    }

    /// The worker's first error, if it has failed.
    fn take_error(&self) -> Option<RecordError> {
        if !self.failed.load(Ordering::Acquire) {
            return None;
        }
        Some(
            self.error
                .lock()
                .map(|mut e| e.take())
                .ok()
                .flatten()
                .unwrap_or_else(|| RecordError::Encode("recording failed earlier".into())),
        )
    }

    fn call<T>(&self, make: impl FnOnce(Reply<T>) -> Message) -> Result<T, RecordError> {
        if let Some(e) = self.take_error() {
            return Err(e);
        }
        let (reply, answer) = sync_channel(1);
        self.tx.send(make(reply)).map_err(|_| gone())?;
        answer.recv().map_err(|_| gone())?
    }
}

impl Recorder for BackgroundRecorders {
    /// `begin` on all recorders (waits for them).
    fn begin(&mut self, meta: &RunMeta) -> Result<(), RecordError> {
        self.call(|r| Message::Begin(Box::new(meta.clone()), r))
    }

    /// Queues a frame; returns an earlier failure of the worker, if any.
    fn record(&mut self, frame: &Frame) -> Result<(), RecordError> {
        if let Some(e) = self.take_error() {
            return Err(e);
        }
        self.tx
            .send(Message::Frame(Box::new(*frame)))
            .map_err(|_| gone())
    }

    /// `transmissibility` on all recorders (waits for them).
    fn transmissibility(&mut self, t: &TransmissibilityRecord) -> Result<(), RecordError> {
        self.call(|r| Message::Transmissibility(Box::new(t.clone()), r))
    }

    /// `spectra` on all recorders (waits for them).
    fn spectra(&mut self, s: &SpectraRecord) -> Result<(), RecordError> {
        self.call(|r| Message::Spectra(Box::new(s.clone()), r))
    }

    /// `finish` on all recorders (each is attempted even if another failed, or failed
    /// earlier); waits for them and returns the files.
    fn finish(&mut self, status: &RunStatus) -> Result<Vec<PathBuf>, RecordError> {
        let (reply, answer) = sync_channel(1);
        self.tx
            .send(Message::Finish(status.clone(), reply))
            .map_err(|_| gone())?;
        let files = answer.recv().map_err(|_| gone())?;
        if let Some(w) = self.worker.take() {
            // The worker has answered and returns at once; a panic there would already
            // have been reported as a failed call.
            w.join().map_err(|_| gone())?;
        }
        files
    }
}

fn work(
    mut rec: Recorders,
    rx: &Receiver<Message>,
    failed: &AtomicBool,
    error: &Mutex<Option<RecordError>>,
) {
    let fail = |e: RecordError| {
        if let Ok(mut slot) = error.lock() {
            slot.get_or_insert(e);
        }
        failed.store(true, Ordering::Release);
    };
    // A reply nobody waits for any more (the caller has gone) still keeps its error.
    let reply_with = |reply: Reply<()>, r: Result<(), RecordError>| {
        if let Err(std::sync::mpsc::SendError(Err(e))) = reply.send(r) {
            fail(e);
        }
    };
    let mut ok = true;
    while let Ok(m) = rx.recv() {
        match m {
            Message::Begin(meta, reply) => {
                let r = rec.begin(&meta);
                ok &= r.is_ok();
                reply_with(reply, r);
            }
            Message::Frame(f) if ok => {
                if let Err(e) = rec.record(&f) {
                    ok = false;
                    fail(e);
                }
            }
            Message::Frame(_) => {}
            Message::Transmissibility(t, reply) => {
                let r = rec.transmissibility(&t);
                ok &= r.is_ok();
                reply_with(reply, r);
            }
            Message::Spectra(sp, reply) => {
                let r = rec.spectra(&sp);
                ok &= r.is_ok();
                reply_with(reply, r);
            }
            Message::Finish(status, reply) => {
                let _ = reply.send(rec.finish(&status));
                return;
            }
        }
    }
}

#[cfg(test)]
#[allow(clippy::unwrap_used)]
mod tests {
    use super::*;
    use crate::StepOutput;

    /// Logs the calls it gets; fails on the frame numbered `fail_at`.
    struct Log {
        calls: Arc<Mutex<Vec<String>>>,
        fail_at: Option<usize>,
        frames: usize,
    }

    impl Recorder for Log {
        fn begin(&mut self, meta: &RunMeta) -> Result<(), RecordError> {
            self.calls
                .lock()
                .unwrap()
                .push(format!("begin {}", meta.title));
            Ok(())
        }
        fn record(&mut self, frame: &Frame) -> Result<(), RecordError> {
            self.frames += 1;
            if Some(self.frames) == self.fail_at {
                return Err(RecordError::Encode("disk full".into()));
            }
            self.calls
                .lock()
                .unwrap()
                .push(format!("frame {}", frame.out.t_s));
            Ok(())
        }
        fn transmissibility(&mut self, t: &TransmissibilityRecord) -> Result<(), RecordError> {
            self.calls.lock().unwrap().push(format!(
                "tr {} {:?}",
                t.curves.len(),
                t.bode_png.as_ref().map(|p| p.len())
            ));
            Ok(())
        }
        fn spectra(&mut self, s: &SpectraRecord) -> Result<(), RecordError> {
            self.calls
                .lock()
                .unwrap()
                .push(format!("spectra {}", s.groups.len()));
            Ok(())
        }
        fn finish(&mut self, status: &RunStatus) -> Result<Vec<PathBuf>, RecordError> {
            self.calls
                .lock()
                .unwrap()
                .push(format!("finish {status:?}"));
            Ok(vec![PathBuf::from("log")])
        }
    }

    fn meta() -> RunMeta {
        RunMeta {
            title: "t".into(),
            ..Default::default()
        }
    }

    fn output(t_s: f64) -> StepOutput {
        StepOutput {
            t_s,
            ..Default::default()
        }
    }

    #[test]
    fn calls_reach_the_worker_in_order() {
        let calls = Arc::new(Mutex::new(Vec::new()));
        let log = Log {
            calls: calls.clone(),
            fail_at: None,
            frames: 0,
        };
        let mut bg = BackgroundRecorders::spawn(Recorders(vec![Box::new(log)])).unwrap();
        bg.begin(&meta()).unwrap();
        // More frames than the queue holds: the sender must wait, not drop any.
        let n = 3 * QUEUE_FRAMES;
        for k in 0..n {
            let f = Frame {
                out: output(k as f64),
                disturbance: Default::default(),
            };
            bg.record(&f).unwrap();
        }
        bg.transmissibility(&TransmissibilityRecord {
            kind: "force".into(),
            excitation: "force".into(),
            curves: Vec::new(),
            bode_png: Some(vec![1, 2, 3]),
        })
        .unwrap();
        let files = bg.finish(&RunStatus::Complete).unwrap();
        assert_eq!(files, vec![PathBuf::from("log")]);
        let calls = calls.lock().unwrap();
        let mut want = vec!["begin t".to_string()];
        want.extend((0..n).map(|k| format!("frame {}", k as f64)));
        want.push("tr 0 Some(3)".into());
        want.push("finish Complete".into());
        assert_eq!(*calls, want);
    }

    #[test]
    fn a_worker_failure_surfaces_on_this_side_and_finish_still_runs() {
        let calls = Arc::new(Mutex::new(Vec::new()));
        let log = Log {
            calls: calls.clone(),
            fail_at: Some(5),
            frames: 0,
        };
        let mut bg = BackgroundRecorders::spawn(Recorders(vec![Box::new(log)])).unwrap();
        bg.begin(&meta()).unwrap();
        let mut failed_at = None;
        for k in 0..100_000 {
            let f = Frame {
                out: output(k as f64),
                disturbance: Default::default(),
            };
            if let Err(e) = bg.record(&f) {
                assert!(e.to_string().contains("disk full"), "{e}");
                failed_at = Some(k);
                break;
            }
        }
        assert!(failed_at.is_some(), "the failure never surfaced");
        let status = RunStatus::Incomplete {
            reason: "disk full".into(),
        };
        bg.finish(&status).unwrap();
        let calls = calls.lock().unwrap();
        assert_eq!(calls.len(), 1 + 4 + 1, "{calls:?}");
        assert!(calls.last().unwrap().starts_with("finish Incomplete"));
    }
}
