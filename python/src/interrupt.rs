//! Ctrl-C in a long call. Python runs its signal handlers on the main thread only, when that
//! thread looks (`check_signals`); a call that computes on the calling thread without the GIL
//! sees Ctrl-C only when it ends. So the work runs on a worker thread while the calling thread
//! waits without the GIL and looks at the signals every [`POLL`]: on Ctrl-C it sets the
//! engine's cancel flag, waits the short time the work takes to stop, and raises
//! KeyboardInterrupt. Calls into Python the work needs (optimize's callback) are sent back to
//! the calling thread ([`Courier`]), so a callback runs where it would without the worker.

use pyo3::exceptions::{PyKeyboardInterrupt, PyRuntimeError};
use pyo3::prelude::*;
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::mpsc::{channel, Receiver, RecvTimeoutError, Sender};
use std::sync::Arc;
use std::time::Duration;
use stickslip_engine::dynamics::CancelFlag;

/// How often the calling thread looks at the signals: well inside the 0.5 s a Ctrl-C may take.
const POLL: Duration = Duration::from_millis(20);

/// A call into Python made on the calling thread, and where its result goes.
type Call = Box<dyn FnOnce(Python<'_>) -> PyResult<()> + Send>;

enum Message<T> {
    Call(Call, Sender<PyResult<()>>),
    Done(T),
}

/// The work's way back to the calling thread.
pub struct Courier<T> {
    to_caller: Sender<Message<T>>,
}

impl<T> Courier<T> {
    /// Runs `call` on the calling thread (with the GIL) and returns its result; after Ctrl-C
    /// it is not run and the result is KeyboardInterrupt.
    pub fn call(&self, call: Call) -> PyResult<()> {
        let (reply, answer) = channel();
        let interrupted = || PyKeyboardInterrupt::new_err("interrupted");
        if self.to_caller.send(Message::Call(call, reply)).is_err() {
            return Err(interrupted());
        }
        answer.recv().unwrap_or_else(|_| Err(interrupted()))
    }
}

/// A new cancel flag, unset.
pub fn flag() -> CancelFlag {
    Arc::new(AtomicBool::new(false))
}

/// Runs `work` on a worker thread, the calling thread waiting without the GIL and looking at
/// the signals; on Ctrl-C (or any error a signal handler raises) `cancel` is set, the work
/// is waited for and its result dropped, and the handler's error is raised.
pub fn interruptible<T: Send>(
    py: Python<'_>,
    cancel: &CancelFlag,
    work: impl FnOnce(&Courier<T>) -> T + Send,
) -> PyResult<T> {
    let (to_caller, messages) = channel::<Message<T>>();
    std::thread::scope(|scope| {
        let worker = scope.spawn(move || {
            let courier = Courier { to_caller };
            let out = work(&courier);
            let _ = courier.to_caller.send(Message::Done(out));
        });
        let mut messages = messages;
        loop {
            let (got, back) = py.detach(move || (messages.recv_timeout(POLL), messages));
            messages = back;
            match got {
                Ok(Message::Done(out)) => return Ok(out),
                Ok(Message::Call(call, reply)) => {
                    let _ = reply.send(call(py));
                }
                Err(RecvTimeoutError::Timeout) => {}
                Err(RecvTimeoutError::Disconnected) => {
                    let _ = py.detach(|| worker.join());
                    return Err(PyRuntimeError::new_err(
                        "internal error: the computation stopped without a result",
                    ));
                }
            }
            if let Err(e) = py.check_signals() {
                cancel.store(true, Ordering::SeqCst);
                py.detach(move || drain(messages));
                return Err(e);
            }
        }
    })
}

/// Waits for the cancelled work to end, refusing its calls into Python.
fn drain<T>(messages: Receiver<Message<T>>) {
    while let Ok(message) = messages.recv() {
        match message {
            Message::Call(_, reply) => {
                let _ = reply.send(Err(PyKeyboardInterrupt::new_err("interrupted")));
            }
            Message::Done(_) => return,
        }
    }
}
