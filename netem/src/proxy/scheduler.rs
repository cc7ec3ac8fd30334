//! The proxy's scheduling thread: both links' netem models and every send, on
//! one thread with absolute timestamps since the proxy's epoch.

use super::*;

pub(super) struct ClientOut {
    addr: SocketAddr,
    socket: StdUdpSocket,
}

/// The scheduling thread: both links, all sends.
pub(super) struct Scheduler {
    pub(super) epoch: Instant,
    pub(super) up: Link<Datagram>,
    pub(super) down: Link<Datagram>,
    pub(super) listen: StdUdpSocket,
    pub(super) clients: Vec<ClientOut>,
    pub(super) rx: Receiver<Msg>,
    pub(super) pool: Arc<Pool>,
    pub(super) log: Option<BufWriter<File>>,
    pub(super) counters: Arc<Counters>,
    pub(super) send_errors: u64,
    pub(super) up_late: Histogram<u64>,
    pub(super) down_late: Histogram<u64>,
    pub(super) on_report: Option<Reporter>,
    pub(super) spin_ns: u64,
}

impl Scheduler {
    fn now_ns(&self) -> TimeNs {
        ns_since(self.epoch, Instant::now())
    }

    pub(super) fn run(mut self) -> ProxyStats {
        'outer: loop {
            let now = self.now_ns();
            self.deliver(now);
            self.flush_log(false);
            let deadline = match (self.up.next_deadline(), self.down.next_deadline()) {
                (Some(a), Some(b)) => Some(a.min(b)),
                (a, b) => a.or(b),
            };
            let msg = match deadline {
                None => match self.rx.recv() {
                    Ok(m) => Some(m),
                    Err(_) => break,
                },
                Some(d) if d <= now => match self.rx.try_recv() {
                    Ok(m) => Some(m),
                    Err(TryRecvError::Empty) => None,
                    Err(TryRecvError::Disconnected) => break,
                },
                Some(d) if d - now > self.spin_ns => {
                    let wait = Duration::from_nanos(d - now - self.spin_ns);
                    match self.rx.recv_timeout(wait) {
                        Ok(m) => Some(m),
                        Err(RecvTimeoutError::Timeout) => None,
                        Err(RecvTimeoutError::Disconnected) => break,
                    }
                }
                Some(d) => loop {
                    match self.rx.try_recv() {
                        Ok(m) => break Some(m),
                        Err(TryRecvError::Disconnected) => break 'outer,
                        Err(TryRecvError::Empty) if self.now_ns() >= d => break None,
                        Err(TryRecvError::Empty) => std::hint::spin_loop(),
                    }
                },
            };
            if let Some(m) = msg {
                if !self.handle(m) {
                    break;
                }
                // Take what else has arrived, bounded so sends are not starved.
                for _ in 0..64 {
                    match self.rx.try_recv() {
                        Ok(m) => {
                            if !self.handle(m) {
                                break 'outer;
                            }
                        }
                        Err(_) => break,
                    }
                }
            }
        }
        self.flush_log(true);
        self.snapshot()
    }

    /// Handles one message; false on shutdown.
    fn handle(&mut self, m: Msg) -> bool {
        match m {
            Msg::NewClient { idx, addr, socket } => {
                debug_assert_eq!(idx as usize, self.clients.len());
                if let Some(w) = &mut self.log {
                    let _ = writeln!(w, "client {idx} {addr}");
                }
                self.clients.push(ClientOut { addr, socket });
            }
            Msg::Up { at, dgram } => {
                let t = ns_since(self.epoch, at);
                self.up.enqueue(t, dgram);
            }
            Msg::Down { at, dgram } => {
                let t = ns_since(self.epoch, at);
                self.down.enqueue(t, dgram);
            }
            Msg::Report => {
                self.flush_log(true);
                if let Some(r) = &self.on_report {
                    r(&self.snapshot());
                }
            }
            Msg::Shutdown => return false,
        }
        true
    }

    /// Sends everything due at `now`.
    fn deliver(&mut self, now: TimeNs) {
        while let Some(d) = self.up.poll(now) {
            let sent = self
                .clients
                .get(d.packet.client as usize)
                .map(|c| c.socket.send(&d.packet.data));
            self.after_send(sent, d, true);
        }
        while let Some(d) = self.down.poll(now) {
            let sent = self
                .clients
                .get(d.packet.client as usize)
                .map(|c| self.listen.send_to(&d.packet.data, c.addr));
            self.after_send(sent, d, false);
        }
    }

    fn after_send(
        &mut self,
        sent: Option<std::io::Result<usize>>,
        d: Delivered<Datagram>,
        up: bool,
    ) {
        match sent {
            Some(Ok(_)) => {
                let late = self.now_ns().saturating_sub(d.due_ns);
                let h = if up {
                    &mut self.up_late
                } else {
                    &mut self.down_late
                };
                h.saturating_record(late);
            }
            Some(Err(e)) => {
                self.send_errors += 1;
                tracing::debug!("netem proxy: send: {e}");
            }
            None => self.send_errors += 1,
        }
        self.pool.give_back(d.packet.data);
    }

    fn flush_log(&mut self, flush_file: bool) {
        let Some(w) = &mut self.log else { return };
        let write = |w: &mut BufWriter<File>, dir: &str, ev: Event| {
            let _ = writeln!(w, "{dir} {ev}");
        };
        for ev in self.up.drain_events() {
            write(w, "up", ev);
        }
        for ev in self.down.drain_events() {
            write(w, "down", ev);
        }
        if flush_file {
            let _ = w.flush();
        }
    }

    fn snapshot(&self) -> ProxyStats {
        ProxyStats {
            up: self.up.stats().clone(),
            down: self.down.stats().clone(),
            clients: self.clients.len(),
            clients_rejected: self.counters.clients_rejected.load(Ordering::Relaxed),
            channel_full: self.counters.channel_full.load(Ordering::Relaxed),
            send_errors: self.send_errors,
            up_queued: self.up.queue_len(),
            down_queued: self.down.queue_len(),
            up_late_ns: self.up_late.clone(),
            down_late_ns: self.down_late.clone(),
            events_lost: self.up.events_lost() + self.down.events_lost(),
        }
    }
}

pub(super) fn ns_since(epoch: Instant, t: Instant) -> TimeNs {
    t.saturating_duration_since(epoch)
        .as_nanos()
        .min(u128::from(u64::MAX)) as TimeNs
}
