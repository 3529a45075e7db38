"""Kestrel's Python SDK: `Rest`, a typed helper over U0's REST API, and `Grpc`, the kestrel.v1
services with the bearer token on every call. The message classes are `kestrel.v1.*_pb2`,
generated from the repository's proto/ when this package was built."""

from .grpc import Grpc
from .rest import Job, KestrelError, Mission, Rest, Shot

__all__ = ["Grpc", "Job", "KestrelError", "Mission", "Rest", "Shot"]
