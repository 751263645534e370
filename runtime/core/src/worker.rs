//! Work too long for an actor's event loop on a thread of its own: the loop beats the
//! supervisor's heartbeat on every turn, so a plan that takes seconds must not run in it, or the
//! supervisor takes the actor for hung and kills it (again at every request asked again).

use std::sync::mpsc::{self, Receiver, RecvTimeoutError, Sender, TryRecvError};
use std::thread::JoinHandle;
use std::time::Duration;

/// The worker thread is gone (its work panicked); the request not handed over is returned.
#[derive(Debug, thiserror::Error)]
#[error("the worker thread is gone")]
pub struct WorkerGone<Req>(pub Req);

/// One thread that turns requests into answers in order, polled by the event loop.
pub struct Worker<Req, Ans> {
    requests: Sender<Req>,
    answers: Receiver<Ans>,
    /// Requests handed over and not answered yet.
    pending: usize,
    _thread: JoinHandle<()>,
}

impl<Req: Send + 'static, Ans: Send + 'static> Worker<Req, Ans> {
    /// Starts thread `name` running `work` on every request submitted. The thread ends once the
    /// worker is dropped and its last request is answered.
    pub fn spawn(
        name: &str,
        mut work: impl FnMut(Req) -> Ans + Send + 'static,
    ) -> std::io::Result<Self> {
        let (requests, inbox) = mpsc::channel::<Req>();
        let (outbox, answers) = mpsc::channel::<Ans>();
        let thread = std::thread::Builder::new()
            .name(name.to_owned())
            .spawn(move || {
                for request in inbox {
                    if outbox.send(work(request)).is_err() {
                        break;
                    }
                }
            })?;
        Ok(Self {
            requests,
            answers,
            pending: 0,
            _thread: thread,
        })
    }

    /// Hands `request` to the thread.
    pub fn submit(&mut self, request: Req) -> Result<(), WorkerGone<Req>> {
        self.requests.send(request).map_err(|e| WorkerGone(e.0))?;
        self.pending += 1;
        Ok(())
    }

    /// The next answer, if one is ready; `Err` once the thread is gone with requests unanswered.
    pub fn try_take(&mut self) -> Result<Option<Ans>, WorkerGone<()>> {
        match self.answers.try_recv() {
            Ok(answer) => {
                self.pending -= 1;
                Ok(Some(answer))
            }
            Err(TryRecvError::Empty) => Ok(None),
            Err(TryRecvError::Disconnected) if self.pending == 0 => Ok(None),
            Err(TryRecvError::Disconnected) => Err(WorkerGone(())),
        }
    }

    /// The next answer, waiting up to `timeout` for one while requests are unanswered.
    pub fn take_within(&mut self, timeout: Duration) -> Result<Option<Ans>, WorkerGone<()>> {
        if self.pending == 0 || timeout.is_zero() {
            return self.try_take();
        }
        match self.answers.recv_timeout(timeout) {
            Ok(answer) => {
                self.pending -= 1;
                Ok(Some(answer))
            }
            Err(RecvTimeoutError::Timeout) => Ok(None),
            Err(RecvTimeoutError::Disconnected) => Err(WorkerGone(())),
        }
    }

    /// Requests handed over and not answered yet.
    pub fn pending(&self) -> usize {
        self.pending
    }
}

#[cfg(test)]
mod tests {
    use std::time::{Duration, Instant};

    use super::*;

    fn take_within(worker: &mut Worker<u32, u32>, limit: Duration) -> Option<u32> {
        let start = Instant::now();
        while start.elapsed() < limit {
            if let Some(answer) = worker.try_take().expect("worker alive") {
                return Some(answer);
            }
            std::thread::sleep(Duration::from_millis(1));
        }
        None
    }

    #[test]
    fn answers_come_in_request_order_while_the_caller_goes_on() {
        let mut worker = Worker::spawn("test-worker", |n: u32| {
            std::thread::sleep(Duration::from_millis(20));
            n * 2
        })
        .unwrap();
        worker.submit(1).unwrap();
        worker.submit(2).unwrap();
        assert_eq!(
            worker.try_take().unwrap(),
            None,
            "the caller is not blocked"
        );
        assert_eq!(worker.pending(), 2);
        let limit = Duration::from_secs(5);
        assert_eq!(take_within(&mut worker, limit), Some(2));
        assert_eq!(take_within(&mut worker, limit), Some(4));
        assert_eq!(worker.pending(), 0);
        worker.submit(3).unwrap();
        assert_eq!(
            worker.take_within(limit).unwrap(),
            Some(6),
            "waits for a quick answer"
        );
        assert_eq!(
            worker.take_within(limit).unwrap(),
            None,
            "nothing to wait for"
        );
    }

    #[test]
    fn a_worker_whose_work_panicked_says_so_and_hands_back_the_request() {
        let mut worker =
            Worker::spawn("test-worker", |_: u32| -> u32 { panic!("bad work") }).unwrap();
        worker.submit(1).unwrap();
        let start = Instant::now();
        let gone = loop {
            match worker.try_take() {
                Err(gone) => break gone,
                Ok(_) => assert!(
                    start.elapsed() < Duration::from_secs(5),
                    "worker never ends"
                ),
            }
            std::thread::sleep(Duration::from_millis(1));
        };
        assert_eq!(gone.0, ());
        let Err(WorkerGone(request)) = worker.submit(7) else {
            panic!("a gone worker takes no request");
        };
        assert_eq!(request, 7);
    }
}
