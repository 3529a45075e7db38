//! Who may hold a connection: at most [`ConnectionLimits::total`] connections at once, at most
//! [`ConnectionLimits::per_peer`] from one IP address, and each closed unless a request on it has
//! presented a valid token within [`ConnectionLimits::authenticate_within`]. One [`Gate`] serves
//! both listeners, so REST and gRPC share the caps. A connection over a cap is closed at once,
//! before a byte is read.

use std::collections::HashMap;
use std::future::Future;
use std::io;
use std::net::IpAddr;
use std::pin::Pin;
use std::sync::atomic::{AtomicBool, AtomicU32, Ordering};
use std::sync::{Arc, Mutex};
use std::task::{Context, Poll};
use std::time::Duration;

use tokio::io::{AsyncRead, AsyncWrite, ReadBuf};
use tokio::net::{TcpListener, TcpStream};
use tokio::time::Sleep;
use tonic::transport::server::Connected;

/// The caps on connections, for both APIs together.
#[derive(Clone, Copy, Debug)]
pub struct ConnectionLimits {
    /// Connections open at once, REST and gRPC together.
    pub total: u32,
    /// Connections open at once from one IP address.
    pub per_peer: u32,
    /// A connection on which no request has presented a valid token by then is closed
    /// (probes of the open health routes included: they reconnect).
    pub authenticate_within: Duration,
    /// A gRPC or HTTP/2 connection this old is asked to close (GOAWAY) once its open calls end; a
    /// worker's session stream is not cut, and clients reconnect for their next call.
    pub max_age: Duration,
}

impl Default for ConnectionLimits {
    fn default() -> Self {
        ConnectionLimits {
            total: 4096,
            per_peer: 512,
            authenticate_within: Duration::from_secs(10),
            max_age: Duration::from_secs(300),
        }
    }
}

/// Counts open connections against [`ConnectionLimits`].
#[derive(Debug)]
pub(crate) struct Gate {
    /// The caps.
    limits: ConnectionLimits,
    /// Open connections: in total, and by peer address.
    open: Mutex<(u32, HashMap<IpAddr, u32>)>,
}

impl Gate {
    /// A gate with no connection open.
    pub(crate) fn new(limits: ConnectionLimits) -> Arc<Gate> {
        Arc::new(Gate { limits, open: Mutex::new((0, HashMap::new())) })
    }

    /// The caps this gate enforces.
    pub(crate) fn limits(&self) -> ConnectionLimits {
        self.limits
    }

    /// Lets `stream` in, or drops it (closing it) when a cap is reached.
    pub(crate) fn admit(self: &Arc<Self>, stream: TcpStream) -> Option<GatedStream> {
        let peer = stream.peer_addr().ok()?;
        {
            let mut open = self.open.lock().unwrap_or_else(|p| p.into_inner());
            let (total, by_peer) = &mut *open;
            let from_peer = by_peer.entry(peer.ip()).or_insert(0);
            if *total >= self.limits.total || *from_peer >= self.limits.per_peer {
                if *from_peer == 0 {
                    by_peer.remove(&peer.ip());
                }
                tracing::debug!(%peer, "connection refused: at the connection cap");
                return None;
            }
            *total += 1;
            *from_peer += 1;
        }
        // Small answers are not held back for the peer's delayed ACK (Nagle's algorithm): without
        // it each small gRPC message after a large one waits about 30 ms.
        if let Err(e) = stream.set_nodelay(true) {
            tracing::debug!(%peer, error = %e, "could not set TCP_NODELAY");
        }
        let info =
            ConnectionInfo { authenticated: Arc::new(AtomicBool::new(false)), in_flight: Arc::new(AtomicU32::new(0)) };
        Some(GatedStream {
            io: stream,
            deadline: Some(Box::pin(tokio::time::sleep(self.limits.authenticate_within))),
            slot: Slot { gate: self.clone(), peer: peer.ip() },
            info,
        })
    }

    /// The gRPC listener's connections, gated; accept errors (out of descriptors) are logged,
    /// waited out and skipped.
    pub(crate) fn incoming(
        self: Arc<Self>,
        listener: TcpListener,
    ) -> impl futures::Stream<Item = io::Result<GatedStream>> + Send + 'static {
        futures::stream::unfold((self, listener), |(gate, listener)| async move {
            loop {
                match listener.accept().await {
                    Ok((stream, _)) => {
                        if let Some(gated) = gate.admit(stream) {
                            return Some((Ok(gated), (gate, listener)));
                        }
                    }
                    Err(e) => {
                        tracing::warn!(error = %e, "accept failed");
                        tokio::time::sleep(Duration::from_millis(50)).await;
                    }
                }
            }
        })
    }
}

/// One connection's place under the caps, given back when the connection is dropped.
#[derive(Debug)]
struct Slot {
    /// The gate it counts against.
    gate: Arc<Gate>,
    /// The peer it counts for.
    peer: IpAddr,
}

impl Drop for Slot {
    fn drop(&mut self) {
        let mut open = self.gate.open.lock().unwrap_or_else(|p| p.into_inner());
        let (total, by_peer) = &mut *open;
        *total = total.saturating_sub(1);
        if let Some(n) = by_peer.get_mut(&self.peer) {
            *n = n.saturating_sub(1);
            if *n == 0 {
                by_peer.remove(&self.peer);
            }
        }
    }
}

/// What a request knows of its connection: the marks the authentication middleware sets (a
/// token verified on it, requests in flight). tonic puts it in every request's extensions (as
/// `TlsConnectInfo<ConnectionInfo>` over TLS); the REST listener does the same.
#[derive(Clone, Debug)]
pub(crate) struct ConnectionInfo {
    /// Set once a request on this connection has presented a valid token.
    authenticated: Arc<AtomicBool>,
    /// Requests on this connection being answered: the deadline waits for them (a readiness
    /// probe may take the database's busy timeout to answer).
    in_flight: Arc<AtomicU32>,
}

impl ConnectionInfo {
    /// Marks the connection authenticated: its deadline no longer applies.
    pub(crate) fn authenticated(&self) {
        self.authenticated.store(true, Ordering::Relaxed);
    }
}

/// A TCP stream under the gate: it holds its slot while open, and fails its reads once the
/// authentication deadline passes unmarked (hyper and h2 then close the connection).
#[derive(Debug)]
pub(crate) struct GatedStream {
    /// The socket.
    io: TcpStream,
    /// Fires when the connection has to be authenticated; `None` once it is.
    deadline: Option<Pin<Box<Sleep>>>,
    /// Its place under the caps.
    slot: Slot,
    /// What requests on it see.
    info: ConnectionInfo,
}

impl GatedStream {
    /// What requests on this connection see of it.
    pub(crate) fn info(&self) -> ConnectionInfo {
        self.info.clone()
    }

    /// An error once the deadline has passed with no token verified. Polling the timer also
    /// wakes a connection whose peer sends nothing at all.
    fn check_deadline(&mut self, cx: &mut Context<'_>) -> io::Result<()> {
        if self.info.authenticated.load(Ordering::Relaxed) {
            self.deadline = None;
        }
        let Some(deadline) = self.deadline.as_mut() else { return Ok(()) };
        if deadline.as_mut().poll(cx).is_pending() {
            return Ok(());
        }
        if self.info.in_flight.load(Ordering::Relaxed) > 0 {
            // A request is being answered: look again shortly, and close once it is done.
            deadline.as_mut().reset(tokio::time::Instant::now() + Duration::from_millis(250));
            let _ = deadline.as_mut().poll(cx);
            return Ok(());
        }
        tracing::debug!(peer = %self.slot.peer, "connection closed: no valid token in time");
        Err(io::Error::new(io::ErrorKind::TimedOut, "no request with a valid token in time"))
    }
}

impl AsyncRead for GatedStream {
    fn poll_read(mut self: Pin<&mut Self>, cx: &mut Context<'_>, buf: &mut ReadBuf<'_>) -> Poll<io::Result<()>> {
        if let Err(e) = self.check_deadline(cx) {
            return Poll::Ready(Err(e));
        }
        Pin::new(&mut self.io).poll_read(cx, buf)
    }
}

impl AsyncWrite for GatedStream {
    fn poll_write(mut self: Pin<&mut Self>, cx: &mut Context<'_>, buf: &[u8]) -> Poll<io::Result<usize>> {
        Pin::new(&mut self.io).poll_write(cx, buf)
    }

    fn poll_flush(mut self: Pin<&mut Self>, cx: &mut Context<'_>) -> Poll<io::Result<()>> {
        Pin::new(&mut self.io).poll_flush(cx)
    }

    fn poll_shutdown(mut self: Pin<&mut Self>, cx: &mut Context<'_>) -> Poll<io::Result<()>> {
        Pin::new(&mut self.io).poll_shutdown(cx)
    }

    fn poll_write_vectored(
        mut self: Pin<&mut Self>,
        cx: &mut Context<'_>,
        bufs: &[io::IoSlice<'_>],
    ) -> Poll<io::Result<usize>> {
        Pin::new(&mut self.io).poll_write_vectored(cx, bufs)
    }

    fn is_write_vectored(&self) -> bool {
        self.io.is_write_vectored()
    }
}

impl Connected for GatedStream {
    type ConnectInfo = ConnectionInfo;

    fn connect_info(&self) -> ConnectionInfo {
        self.info()
    }
}

/// The connection a request came on (plain or TLS, REST or gRPC).
fn connection_of(extensions: &axum::http::Extensions) -> Option<&ConnectionInfo> {
    extensions.get::<ConnectionInfo>().or_else(|| {
        extensions.get::<tonic::transport::server::TlsConnectInfo<ConnectionInfo>>().map(|tls| tls.get_ref())
    })
}

/// Marks the connection a request came on authenticated.
pub(crate) fn mark_authenticated(extensions: &axum::http::Extensions) {
    if let Some(info) = connection_of(extensions) {
        info.authenticated();
    }
}

/// The leaf client certificate (DER) the request's TLS connection presented, if any.
pub(crate) fn client_certificate(extensions: &axum::http::Extensions) -> Option<Vec<u8>> {
    let tls = extensions.get::<tonic::transport::server::TlsConnectInfo<ConnectionInfo>>()?;
    tls.peer_certs()?.first().map(|c| c.as_ref().to_vec())
}

/// Counts a request in flight on its connection until the guard is dropped.
pub(crate) fn in_flight(extensions: &axum::http::Extensions) -> Option<InFlight> {
    let counter = connection_of(extensions)?.in_flight.clone();
    counter.fetch_add(1, Ordering::Relaxed);
    Some(InFlight(counter))
}

/// A request being answered, counted on its connection.
pub(crate) struct InFlight(Arc<AtomicU32>);

impl Drop for InFlight {
    fn drop(&mut self) {
        self.0.fetch_sub(1, Ordering::Relaxed);
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[tokio::test]
    async fn the_caps_hold_and_a_closed_connection_gives_its_place_back() {
        let listener = TcpListener::bind("127.0.0.1:0").await.unwrap();
        let addr = listener.local_addr().unwrap();
        let gate = Gate::new(ConnectionLimits { total: 3, per_peer: 2, ..ConnectionLimits::default() });
        let mut admitted = Vec::new();
        let mut refused = 0;
        for _ in 0..3 {
            let _client = TcpStream::connect(addr).await.unwrap();
            let (server_side, _) = listener.accept().await.unwrap();
            match gate.admit(server_side) {
                Some(g) => admitted.push((g, _client)),
                None => refused += 1,
            }
        }
        // Every connection comes from 127.0.0.1: the per-peer cap of 2 refuses the third.
        assert_eq!((admitted.len(), refused), (2, 1));
        admitted.pop();
        let _client = TcpStream::connect(addr).await.unwrap();
        let (server_side, _) = listener.accept().await.unwrap();
        assert!(gate.admit(server_side).is_some(), "a closed connection's place was not given back");
    }
}
