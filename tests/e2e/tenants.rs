//! Tenants: a mission or job belongs to the token that created it. An operator sees and cancels
//! its own (another's is not found, on REST and gRPC alike); a viewer reads every one; an admin
//! reads and cancels every one.

use kestrel_client::grpc::{self, CancelJobRequest, CancelMissionRequest, GetMissionRequest, ListMissionsRequest};
use kestrel_client::{ClientError, Rest};

use crate::harness::*;

/// The code of a call that must fail.
fn code<T>(answer: Result<tonic::Response<T>, tonic::Status>) -> tonic::Code {
    answer.map(|_| ()).unwrap_err().code()
}

fn status_of(answer: Result<serde_json::Value, ClientError>) -> u16 {
    match answer {
        Ok(_) => 200,
        Err(ClientError::Api { status, .. }) => status,
        Err(e) => panic!("{e}"),
    }
}

#[tokio::test(flavor = "multi_thread")]
async fn an_operator_sees_and_cancels_only_its_own_and_an_admin_every_one() {
    let dir = temp_dir("tenants");
    let server = Server::start(&dir, 3000);
    let alice = server.rest();
    let bob_token = mint(server.db(), "operator", "bob");
    let bob = Rest::new(&server.http).with_token(&bob_token);
    let admin_token = mint(server.db(), "admin", "admin");
    let admin = Rest::new(&server.http).with_token(&admin_token);
    let viewer = Rest::new(&server.http).with_token(&server.tokens.viewer);

    // Alice's mission (lockstep, no worker: it waits at its first step) and her queued job.
    let mission = submit(&alice, "small", 61, true).await;
    assert_eq!(mission.owner.as_deref(), Some(token_id(&server.tokens.operator)));
    let job = alice
        .post_json("/jobs", &serde_json::json!({ "kind": "eval", "spec": { "scenario": "small", "method": "greedy-fine", "episodes": 1, "seed": 50 } }))
        .await
        .unwrap();
    let job_id = job["id"].as_str().unwrap().to_string();
    assert_eq!(job["owner"], token_id(&server.tokens.operator));
    let (m, j) = (format!("/missions/{}", mission.id), format!("/jobs/{job_id}"));

    // Bob, another operator: nothing of Alice's exists for him, on any route.
    for path in
        [m.clone(), format!("{m}/tasks"), format!("{m}/spec"), format!("{m}/uavs"), format!("{m}/report"), j.clone()]
    {
        assert_eq!(status_of(bob.get_json(&path).await), 404, "{path}");
    }
    assert!(bob.missions().await.unwrap().is_empty(), "bob's list shows alice's mission");
    assert_eq!(bob.get_json("/jobs").await.unwrap()["jobs"], serde_json::json!([]));
    assert!(matches!(bob.cancel_mission(&mission.id).await, Err(ClientError::Api { status: 404, .. })));
    let mut bob_missions = grpc::missions(&server.grpc, Some(&bob_token)).await.unwrap();
    assert_eq!(
        code(bob_missions.get_mission(GetMissionRequest { id: mission.id.clone() }).await),
        tonic::Code::NotFound
    );
    assert_eq!(
        code(bob_missions.cancel_mission(CancelMissionRequest { id: mission.id.clone() }).await),
        tonic::Code::NotFound
    );
    let listed = bob_missions.list_missions(ListMissionsRequest::default()).await.unwrap().into_inner();
    assert!(listed.missions.is_empty());
    let mut bob_jobs = grpc::jobs(&server.grpc, Some(&bob_token)).await.unwrap();
    assert_eq!(code(bob_jobs.cancel_job(CancelJobRequest { id: job_id.clone() }).await), tonic::Code::NotFound);
    // Still running and queued: Bob's cancels did nothing.
    assert_eq!(alice.mission(&mission.id).await.unwrap().status, kestrel_client::MissionStatus::Running);
    assert_eq!(alice.get_json(&j).await.unwrap()["status"], "queued");

    // A viewer reads every mission and job, and cancels none.
    assert_eq!(viewer.mission(&mission.id).await.unwrap().id, mission.id);
    assert_eq!(viewer.get_json(&j).await.unwrap()["id"], job_id.as_str());
    assert!(viewer.missions().await.unwrap().iter().any(|x| x.id == mission.id));
    assert!(matches!(viewer.cancel_mission(&mission.id).await, Err(ClientError::Api { status: 403, .. })));

    // An admin sees them and cancels them.
    assert!(admin.missions().await.unwrap().iter().any(|x| x.id == mission.id));
    let cancelled = admin.cancel_mission(&mission.id).await.unwrap();
    assert_eq!(cancelled.status, kestrel_client::MissionStatus::Cancelled);
    let mut admin_jobs = grpc::jobs(&server.grpc, Some(&admin_token)).await.unwrap();
    let job = admin_jobs.cancel_job(CancelJobRequest { id: job_id.clone() }).await.unwrap().into_inner();
    assert_eq!(job.owner, token_id(&server.tokens.operator));
    assert_eq!(alice.get_json(&j).await.unwrap()["status"], "cancelled");
}
