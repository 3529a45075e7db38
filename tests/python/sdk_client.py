"""The Python SDK (sdk/python, installed with pip) against a running U0: a mission created
over REST, watched over gRPC to its end, found again in the paged list, and a refusal read as a
typed error. Used by the end-to-end tests.

    KESTREL_TOKEN=kst_... python tests/python/sdk_client.py --http http://127.0.0.1:8080 --grpc 127.0.0.1:50051
"""

import argparse
import os
import sys

from kestrel.v1 import job_pb2, mission_pb2
from kestrel_client import Grpc, KestrelError, Rest


def main() -> int:
    ap = argparse.ArgumentParser()
    ap.add_argument("--http", required=True)
    ap.add_argument("--grpc", required=True)
    args = ap.parse_args()
    token = os.environ["KESTREL_TOKEN"]
    rest = Rest(args.http, token=token)
    assert rest.healthy(), "U0 answers /healthz"
    mission = rest.create_mission(preset="small", seed=12, lockstep=True)
    assert mission.status == "running", mission

    grpc = Grpc(args.grpc, token=token)
    last = None
    for update in grpc.missions.WatchMission(mission_pb2.WatchMissionRequest(id=mission.id)):
        last = update
    assert last is not None and last.status == mission_pb2.MISSION_STATUS_COMPLETED, last

    done = rest.mission(mission.id)
    assert done.status == "completed" and done.step == last.step, done
    assert any(m.id == mission.id for m in rest.missions()), "the paged list holds the mission"
    # The flown route and the pictures: a shot per image, a PNG per flagged element.
    shots = rest.shots(mission.id)
    assert shots and {s.resolution for s in shots} <= {"coarse", "fine"}, shots[:3]
    assert all(len(s.position) == 3 and len(s.aim) == 3 for s in shots), shots[:3]
    flagged = rest.report(mission.id)["flagged"]
    assert flagged, "a small mission flags suspects"
    png = rest.element_image(mission.id, flagged[0]["task"], flagged[0]["element"], view="coarse")
    assert isinstance(png, bytes) and png.startswith(b"\x89PNG"), png[:8]
    try:
        rest.element_image(mission.id, flagged[0]["task"], flagged[0]["element"], view="sideways")
        raise AssertionError("an unknown view must be refused")
    except KestrelError as e:
        assert (e.status, e.field) == (400, "view"), e
    page = grpc.missions.ListMissions(mission_pb2.ListMissionsRequest(page_size=1))
    assert len(page.missions) == 1
    assert list(rest.jobs()) == [] and grpc.jobs.ListJobs(job_pb2.ListJobsRequest()).jobs == []
    # A mission and a job are their token's: owner is the token's public id.
    assert done.owner == token.split("_")[1], done
    # A retried job submission with the same key returns the first job.
    spec = {"scenario": "small", "method": "greedy-fine", "episodes": 1, "seed": 12}
    job = rest.create_job("eval", spec, idempotency_key="py-job-1")
    again = rest.create_job("eval", spec, idempotency_key="py-job-1")
    assert again.id == job.id and job.owner == done.owner, (job, again)

    try:
        rest.mission("no-such-mission")
        raise AssertionError("a missing mission must be refused")
    except KestrelError as e:
        assert (e.status, e.code) == (404, "not_found"), e
    try:
        Rest(args.http).missions().__next__()
        raise AssertionError("no token must be refused")
    except KestrelError as e:
        assert e.status == 401 and e.field == "Authorization", e
    grpc.close()
    print(f"sdk: mission {done.id} completed after {done.step} steps, {done.detections} detections")
    return 0


if __name__ == "__main__":
    sys.exit(main())
