//! U0 started in-process on port 0 through the crate's public API only (`start`, `ServerConfig`,
//! `tokens`), talked to as any client would: health is open, everything else needs a token of the
//! right role, and a lockstep mission flown by a streaming worker ends with its detections stored.

#[path = "../benches/common/mod.rs"]
mod common;

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn a_u0_started_in_process_guards_its_routes_and_flies_a_mission() {
    let dir = std::env::temp_dir().join(format!("kestrel-test-in-process-{}", std::process::id()));
    let u0 = common::start_u0(&dir, 1).await;
    let http = u0.http();
    let status = |r: reqwest::Response| r.status().as_u16();
    assert_eq!(status(u0.rest.get(format!("{http}/healthz")).send().await.unwrap()), 200);
    assert_eq!(status(u0.rest.get(format!("{http}/missions")).send().await.unwrap()), 401);
    let as_worker = u0.rest.get(format!("{http}/missions")).bearer_auth(&u0.worker_token).send().await.unwrap();
    assert_eq!(status(as_worker), 403, "a worker token is for the agent service only");

    let worker = tokio::spawn(common::bench_worker(u0.grpc(), u0.worker_token.clone(), 2));
    let id = common::lockstep_mission(&u0, common::mission(2, 10, 12, 6)).await;
    let report = worker.await.unwrap();
    let mission = u0.mission(&id).await;
    assert_eq!(mission["status"], "completed");
    assert_eq!(mission["step"], 6);
    assert_eq!(report.rejected, 0);
    assert!(report.acked > 0, "the hovering UAVs see their task points");
    // The last step's acks race the end of the session; what was acknowledged is stored.
    let stored = mission["detections"].as_u64().unwrap();
    assert!(stored >= report.acked, "every acknowledged detection is stored: {stored} stored, {} acked", report.acked);
    let _ = std::fs::remove_dir_all(&dir);
}
