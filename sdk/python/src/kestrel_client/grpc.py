"""The kestrel.v1 gRPC services with the bearer token on every call."""

from __future__ import annotations

from typing import Optional

import grpc as _grpc

from kestrel.v1 import job_pb2_grpc, mission_pb2_grpc


class _Bearer(_grpc.UnaryUnaryClientInterceptor, _grpc.UnaryStreamClientInterceptor):
    """Adds `authorization: Bearer <token>` to every call's metadata."""

    def __init__(self, token: str):
        self._metadata = ("authorization", f"Bearer {token}")

    def _with_token(self, details):
        return _Details(details, list(details.metadata or []) + [self._metadata])

    def intercept_unary_unary(self, continuation, details, request):
        return continuation(self._with_token(details), request)

    def intercept_unary_stream(self, continuation, details, request):
        return continuation(self._with_token(details), request)


class _Details(_grpc.ClientCallDetails):
    """A call's details with other metadata."""

    def __init__(self, base, metadata):
        self.method = base.method
        self.timeout = base.timeout
        self.metadata = metadata
        self.credentials = base.credentials
        self.wait_for_ready = getattr(base, "wait_for_ready", None)
        self.compression = getattr(base, "compression", None)


class Grpc:
    """U0's gRPC API at `target` (`host:port`, or `https://host:port` for TLS with the system's or
    `root_certificates`' trust), as `missions` and `jobs` stubs."""

    def __init__(self, target: str, token: Optional[str] = None, root_certificates: Optional[bytes] = None):
        if target.startswith("https://"):
            credentials = _grpc.ssl_channel_credentials(root_certificates=root_certificates)
            channel = _grpc.secure_channel(target[len("https://"):], credentials)
        else:
            channel = _grpc.insecure_channel(target.removeprefix("http://"))
        self.channel = _grpc.intercept_channel(channel, _Bearer(token)) if token else channel
        self.missions = mission_pb2_grpc.MissionServiceStub(self.channel)
        self.jobs = job_pb2_grpc.JobServiceStub(self.channel)

    def close(self) -> None:
        """Closes the channel."""
        self.channel.close()
