//! The way back to one worker's session: a bounded queue of server messages. A worker that stops
//! reading fills it; U0 then cuts the session (its leases move as for a silent worker) instead of
//! queueing without bound.

use std::time::Duration;

use kestrel_proto::v1;
use tokio::sync::mpsc;
use tokio_util::sync::CancellationToken;
use tonic::Status;

/// Messages a session may have queued for its worker: a step's Observe, a Screen and an ack for
/// each of the most UAVs a worker flies, and room for a few steps more.
pub(crate) const CAPACITY: usize = 4 * crate::registry::MAX_UAVS_PER_WORKER as usize;

/// One session's queue to its worker, and the switch that cuts the session.
#[derive(Clone, Debug)]
pub(crate) struct Outbox {
    /// The queue; the session's response stream reads the other end.
    tx: mpsc::Sender<Result<v1::ServerMessage, Status>>,
    /// Cancelled when the worker stopped reading: the session ends.
    cut: CancellationToken,
}

/// The response stream of a session.
pub(crate) type Stream = std::pin::Pin<Box<dyn futures::Stream<Item = Result<v1::ServerMessage, Status>> + Send>>;

impl Outbox {
    /// A new queue and the response stream that drains it; once cut, the stream ends with
    /// RESOURCE_EXHAUSTED.
    pub(crate) fn open() -> (Outbox, Stream) {
        let (tx, rx) = mpsc::channel(CAPACITY);
        let cut = CancellationToken::new();
        let stream = futures::stream::unfold((rx, cut.clone(), false), |(mut rx, cut, ended)| async move {
            if ended {
                return None;
            }
            tokio::select! {
                biased;
                () = cut.cancelled() => {
                    let status = Status::resource_exhausted(format!(
                        "the worker did not read its session stream ({CAPACITY} messages waiting); session closed"
                    ));
                    Some((Err(status), (rx, cut, true)))
                }
                m = rx.recv() => m.map(|m| (m, (rx, cut, false))),
            }
        });
        (Outbox { tx, cut }, Box::pin(stream))
    }

    /// Queues `message`; false when the session is gone, or when the queue is full, which cuts it.
    pub(crate) fn send(&self, message: Result<v1::ServerMessage, Status>) -> bool {
        match self.tx.try_send(message) {
            Ok(()) => true,
            Err(mpsc::error::TrySendError::Full(_)) => {
                self.cut_off();
                false
            }
            Err(mpsc::error::TrySendError::Closed(_)) => false,
        }
    }

    /// Queues `message`, waiting up to `wait` for room (an ack may wait while the worker catches
    /// up); a worker that has not made room by then is cut off.
    pub(crate) async fn send_within(&self, message: Result<v1::ServerMessage, Status>, wait: Duration) -> bool {
        match self.tx.send_timeout(message, wait).await {
            Ok(()) => true,
            Err(mpsc::error::SendTimeoutError::Timeout(_)) => {
                self.cut_off();
                false
            }
            Err(mpsc::error::SendTimeoutError::Closed(_)) => false,
        }
    }

    /// Ends the session: its stream closes with RESOURCE_EXHAUSTED and its reader stops.
    pub(crate) fn cut_off(&self) {
        if !self.cut.is_cancelled() {
            tracing::warn!("a worker did not read its session stream; closing the session");
        }
        self.cut.cancel();
    }

    /// Resolves once the session has been cut, or its response stream is gone (the transport
    /// ended it): either way nobody reads what the session would send.
    pub(crate) async fn was_cut(&self) {
        tokio::select! {
            () = self.cut.cancelled() => {}
            () = self.tx.closed() => {}
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use futures::StreamExt;

    fn ack(seq: u64) -> Result<v1::ServerMessage, Status> {
        Ok(v1::ServerMessage { kind: Some(v1::server_message::Kind::Ack(v1::Ack { seq })) })
    }

    #[tokio::test]
    async fn a_full_queue_cuts_the_session_and_the_stream_ends_with_resource_exhausted() {
        let (outbox, mut stream) = Outbox::open();
        for seq in 0..CAPACITY as u64 {
            assert!(outbox.send(ack(seq)), "message {seq} of {CAPACITY} did not fit");
        }
        assert!(!outbox.send(ack(u64::MAX)), "a message past the capacity was queued");
        // The cut comes first, before what was queued: the worker was not reading it anyway.
        match stream.next().await {
            Some(Err(status)) => assert_eq!(status.code(), tonic::Code::ResourceExhausted),
            other => panic!("expected RESOURCE_EXHAUSTED, got {other:?}"),
        }
        assert!(stream.next().await.is_none());
        outbox.was_cut().await;
    }

    #[tokio::test]
    async fn a_reading_worker_gets_every_message_in_order() {
        let (outbox, mut stream) = Outbox::open();
        for round in 0..3u64 {
            for seq in 0..CAPACITY as u64 {
                assert!(outbox.send(ack(round * 10_000 + seq)));
            }
            for seq in 0..CAPACITY as u64 {
                let got = stream.next().await.expect("a message").expect("not an error");
                assert_eq!(got.kind, ack(round * 10_000 + seq).unwrap().kind);
            }
        }
    }
}
