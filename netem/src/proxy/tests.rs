//! Tests of the UDP proxy on 127.0.0.1.

use super::*;

/// An echo server on 127.0.0.1:0 for `n` datagrams or until `stop`.
async fn echo() -> (SocketAddr, tokio::task::JoinHandle<()>) {
    let s = UdpSocket::bind("127.0.0.1:0").await.unwrap();
    let a = s.local_addr().unwrap();
    let h = tokio::spawn(async move {
        let mut buf = [0u8; 2048];
        while let Ok((n, from)) = s.recv_from(&mut buf).await {
            let _ = s.send_to(&buf[..n], from).await;
        }
    });
    (a, h)
}

async fn recv_all(c: &UdpSocket, want: usize) -> Vec<Vec<u8>> {
    let mut got = Vec::new();
    let mut buf = [0u8; 2048];
    while got.len() < want {
        match tokio::time::timeout(Duration::from_secs(5), c.recv(&mut buf)).await {
            Ok(Ok(n)) => got.push(buf[..n].to_vec()),
            _ => break,
        }
    }
    got
}

#[tokio::test]
async fn forwards_both_ways_for_several_clients_and_reports() {
    let (server, _echo) = echo().await;
    let mut cfg = ProxyConfig::new("127.0.0.1:0".parse().unwrap(), server);
    cfg.up = "delay 2ms".parse().unwrap();
    cfg.down = "delay 1ms".parse().unwrap();
    let reports = Arc::new(Mutex::new(Vec::new()));
    let r2 = reports.clone();
    cfg.on_report = Some(Arc::new(move |s: &ProxyStats| {
        r2.lock().unwrap().push(s.up.received)
    }));
    let handle = cfg.handle.clone();
    let proxy = tokio::spawn(run_proxy(cfg));
    let addr = handle.local_addr().await;
    let a = UdpSocket::bind("127.0.0.1:0").await.unwrap();
    let b = UdpSocket::bind("127.0.0.1:0").await.unwrap();
    a.connect(addr).await.unwrap();
    b.connect(addr).await.unwrap();
    for i in 0..20u8 {
        a.send(&[b'a', i]).await.unwrap();
        b.send(&[b'b', i]).await.unwrap();
    }
    let ga = recv_all(&a, 20).await;
    let gb = recv_all(&b, 20).await;
    assert_eq!(ga, (0..20u8).map(|i| vec![b'a', i]).collect::<Vec<_>>());
    assert_eq!(gb, (0..20u8).map(|i| vec![b'b', i]).collect::<Vec<_>>());
    handle.request_report();
    for _ in 0..100 {
        if !reports.lock().unwrap().is_empty() {
            break;
        }
        tokio::time::sleep(Duration::from_millis(10)).await;
    }
    assert_eq!(*reports.lock().unwrap(), vec![40]);
    handle.shutdown();
    let stats = proxy.await.unwrap().unwrap();
    assert_eq!(stats.clients, 2);
    assert_eq!((stats.up.sent, stats.down.sent), (40, 40));
    assert!(stats.up.delay_quantile_ns(0.5) >= 1_990_000);
    assert!(stats.to_string().starts_with("up received=40 sent=40"));
}

#[tokio::test]
async fn bounded_clients_reject_the_rest() {
    let (server, _echo) = echo().await;
    let mut cfg = ProxyConfig::new("127.0.0.1:0".parse().unwrap(), server);
    cfg.max_clients = 1;
    let handle = cfg.handle.clone();
    let proxy = tokio::spawn(run_proxy(cfg));
    let addr = handle.local_addr().await;
    let a = UdpSocket::bind("127.0.0.1:0").await.unwrap();
    let b = UdpSocket::bind("127.0.0.1:0").await.unwrap();
    a.send_to(b"1", addr).await.unwrap();
    assert_eq!(recv_all(&a, 1).await.len(), 1);
    b.send_to(b"2", addr).await.unwrap();
    b.send_to(b"3", addr).await.unwrap();
    a.send_to(b"4", addr).await.unwrap();
    assert_eq!(recv_all(&a, 1).await, vec![b"4".to_vec()]);
    handle.shutdown();
    let stats = proxy.await.unwrap().unwrap();
    assert_eq!(stats.clients, 1);
    assert_eq!(stats.clients_rejected, 2);
}

#[tokio::test]
async fn bind_failure_is_an_error_not_a_panic() {
    let taken = std::net::UdpSocket::bind("127.0.0.1:0").unwrap();
    let cfg = ProxyConfig::new(taken.local_addr().unwrap(), taken.local_addr().unwrap());
    assert!(matches!(run_proxy(cfg).await, Err(ProxyError::Bind { .. })));
}

#[test]
fn direction_seeds_differ() {
    let (u, d) = direction_seeds(7);
    assert_eq!(u, 7);
    assert_ne!(u, d);
}
