"""A Python grpcio client for Kestrel, generated from proto/ at run time: submits a mission and
watches it to its end. Used by the end-to-end tests; also a starting point for Python users.

    KESTREL_TOKEN=kst_... python tests/python/mission_client.py --server 127.0.0.1:50051 --proto proto --out /tmp/stubs

The operator token (`kestrel token create --role operator`) comes from KESTREL_TOKEN and goes
with every call as `authorization: Bearer <token>` metadata.
"""

import argparse
import importlib
import os
import pathlib
import sys

import grpc
from grpc_tools import protoc


def generate(proto_root: pathlib.Path, out: pathlib.Path) -> None:
    out.mkdir(parents=True, exist_ok=True)
    files = sorted(str(p.relative_to(proto_root)) for p in (proto_root / "kestrel" / "v1").glob("*.proto"))
    code = protoc.main(["grpc_tools.protoc", f"-I{proto_root}", f"--python_out={out}", f"--grpc_python_out={out}", *files])
    if code != 0:
        raise SystemExit(f"protoc failed with {code}")
    for pkg in (out / "kestrel", out / "kestrel" / "v1"):
        (pkg / "__init__.py").touch()


def main() -> int:
    ap = argparse.ArgumentParser()
    ap.add_argument("--server", required=True, help="host:port of U0's gRPC API")
    ap.add_argument("--proto", required=True, help="the repository's proto/ folder")
    ap.add_argument("--out", required=True, help="where to write the generated stubs")
    ap.add_argument("--preset", default="small")
    ap.add_argument("--seed", type=int, default=12)
    ap.add_argument("--viewer-token", help="also check that this read-only token may not create missions")
    args = ap.parse_args()
    token = os.environ.get("KESTREL_TOKEN")
    if not token:
        raise SystemExit("set KESTREL_TOKEN to an operator token (kestrel token create --role operator)")
    auth = [("authorization", f"Bearer {token}")]

    stubs = pathlib.Path(args.out) / "py-stubs"
    generate(pathlib.Path(args.proto), stubs)
    sys.path.insert(0, str(stubs))
    mission_pb2 = importlib.import_module("kestrel.v1.mission_pb2")
    mission_grpc = importlib.import_module("kestrel.v1.mission_pb2_grpc")

    with grpc.insecure_channel(args.server) as channel:
        missions = mission_grpc.MissionServiceStub(channel)
        try:
            missions.ListMissions(mission_pb2.ListMissionsRequest())
            raise SystemExit("a call without a token should be UNAUTHENTICATED")
        except grpc.RpcError as e:
            assert e.code() == grpc.StatusCode.UNAUTHENTICATED, e.code()
        if args.viewer_token:
            try:
                missions.CreateMission(
                    mission_pb2.CreateMissionRequest(preset=mission_pb2.PresetSource(name=args.preset, seed=args.seed)),
                    metadata=[("authorization", f"Bearer {args.viewer_token}")],
                )
                raise SystemExit("a viewer creating a mission should be PERMISSION_DENIED")
            except grpc.RpcError as e:
                assert e.code() == grpc.StatusCode.PERMISSION_DENIED, e.code()
        # Bytes that are no protobuf message are the caller's error: INVALID_ARGUMENT, not INTERNAL.
        raw = channel.unary_unary("/kestrel.v1.MissionService/CreateMission")
        try:
            raw(b"\xff\xff\xff\xff", metadata=auth)
            raise SystemExit("garbage should be INVALID_ARGUMENT")
        except grpc.RpcError as e:
            assert e.code() == grpc.StatusCode.INVALID_ARGUMENT, (e.code(), e.details())
        try:
            missions.GetMission(mission_pb2.GetMissionRequest(id="no-such-mission"), metadata=auth)
            raise SystemExit("an unknown mission should be NOT_FOUND")
        except grpc.RpcError as e:
            assert e.code() == grpc.StatusCode.NOT_FOUND, e.code()
        created = missions.CreateMission(
            mission_pb2.CreateMissionRequest(
                preset=mission_pb2.PresetSource(name=args.preset, seed=args.seed), lockstep=True, idempotency_key=f"py-{args.seed}"
            ),
            metadata=auth,
        )
        print(f"created {created.id} {created.name}", flush=True)
        last = None
        for update in missions.WatchMission(mission_pb2.WatchMissionRequest(id=created.id), timeout=300, metadata=auth):
            last = update
        status = mission_pb2.MissionStatus.Name(last.status)
        print(f"final {status} step {last.step} detections {last.detections} completion_time {last.metrics.completion_time}")
        return 0 if last.status == mission_pb2.MISSION_STATUS_COMPLETED else 1


if __name__ == "__main__":
    sys.exit(main())
