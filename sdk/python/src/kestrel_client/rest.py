"""A typed helper over U0's REST API (the OpenAPI document at /openapi.json), standard library only."""

from __future__ import annotations

import dataclasses
import json
import urllib.error
import urllib.parse
import urllib.request
from typing import Any, Dict, Iterator, List, Optional


class KestrelError(Exception):
    """A refusal from U0: the HTTP status, the stable error code, the message and the field at fault."""

    def __init__(self, status: int, code: str, message: str, field: Optional[str]):
        super().__init__(f"{status} {code}: {message}" + (f" (field {field})" if field else ""))
        self.status = status
        self.code = code
        self.message = message
        self.field = field


@dataclasses.dataclass(frozen=True)
class Mission:
    """A mission as `GET /missions/{id}` shows it."""

    id: str
    name: str
    status: str
    step: int
    horizon: int
    seed: int
    policy: str
    lockstep: bool
    uavs: int
    task_points: int
    detections: int
    metrics: Dict[str, Any]
    error: Optional[str]
    created_at: str
    # The id of the token that created it: an operator sees and cancels only its own missions.
    owner: Optional[str] = None


@dataclasses.dataclass(frozen=True)
class Job:
    """A job as `GET /jobs/{id}` shows it."""

    id: str
    kind: str
    status: str
    spec: Any
    worker_id: Optional[str] = None
    result: Any = None
    error: Optional[str] = None
    owner: Optional[str] = None


@dataclasses.dataclass(frozen=True)
class Shot:
    """One image a UAV took, as `GET /missions/{id}/shots` lists it."""

    step: int
    uav: int
    # Where the UAV stood [x, y, z], metres in the mission's local frame (x east, y north, z up).
    position: List[float]
    # The point its gimbal aimed at, in the same frame.
    aim: List[float]
    # `coarse` (a survey image) or `fine` (a close view of one element).
    resolution: str
    # Surface elements in view.
    elements: int


def _typed(cls, body: Dict[str, Any]):
    """`cls` from a JSON object, ignoring fields a newer U0 may add."""
    names = {f.name for f in dataclasses.fields(cls)}
    return cls(**{k: v for k, v in body.items() if k in names})


class Rest:
    """U0's REST API at `base_url`, with `token` (`kestrel token create`) on every request."""

    def __init__(self, base_url: str, token: Optional[str] = None, timeout: float = 30.0):
        self.base_url = base_url.rstrip("/")
        self.token = token
        self.timeout = timeout

    def _call(
        self,
        method: str,
        path: str,
        body: Any = None,
        headers: Optional[Dict[str, str]] = None,
        accept: str = "application/json",
    ) -> Any:
        data = None if body is None else json.dumps(body).encode()
        request = urllib.request.Request(self.base_url + path, data=data, method=method)
        request.add_header("Accept", accept)
        if data is not None:
            request.add_header("Content-Type", "application/json")
        if self.token:
            request.add_header("Authorization", f"Bearer {self.token}")
        for k, v in (headers or {}).items():
            request.add_header(k, v)
        try:
            with urllib.request.urlopen(request, timeout=self.timeout) as answer:
                text = answer.read()
                content_type = answer.headers.get("Content-Type", "")
                if content_type.startswith("image/"):
                    return text
                if "json" not in content_type:
                    return text.decode()
                return json.loads(text) if text else None
        except urllib.error.HTTPError as e:
            try:
                err = json.loads(e.read())["error"]
            except (ValueError, KeyError, TypeError):
                err = {"code": "unknown", "message": e.reason}
            raise KestrelError(e.code, err.get("code", "unknown"), err.get("message", ""), err.get("field")) from None

    def _pages(self, path: str, key: str, cls) -> Iterator[Any]:
        cursor = None
        while True:
            query = {"limit": 1000} if cursor is None else {"limit": 1000, "cursor": cursor}
            page = self._call("GET", f"{path}?{urllib.parse.urlencode(query)}")
            for row in page[key]:
                yield _typed(cls, row)
            cursor = page.get("next_cursor")
            if cursor is None:
                return

    def healthy(self) -> bool:
        """Whether U0 answers `GET /healthz`."""
        try:
            self._call("GET", "/healthz")
            return True
        except (KestrelError, OSError, ValueError):
            return False

    def create_mission(
        self,
        *,
        preset: Optional[str] = None,
        seed: Optional[int] = None,
        spec: Optional[Dict[str, Any]] = None,
        policy: Optional[str] = None,
        lockstep: Optional[bool] = None,
        idempotency_key: Optional[str] = None,
    ) -> Mission:
        """`POST /missions`: a preset (`small`, `medium`, `paper-default`, `paper-hard`) or a full spec."""
        body: Dict[str, Any] = {}
        if preset is not None:
            body["preset"] = {"name": preset, "seed": seed or 0}
        if spec is not None:
            body["spec"] = spec
        if seed is not None:
            body["seed"] = seed
        if policy is not None:
            body["policy"] = policy
        if lockstep is not None:
            body["lockstep"] = lockstep
        headers = {"Idempotency-Key": idempotency_key} if idempotency_key else None
        return _typed(Mission, self._call("POST", "/missions", body, headers))

    def mission(self, mission_id: str) -> Mission:
        """`GET /missions/{id}`."""
        return _typed(Mission, self._call("GET", f"/missions/{urllib.parse.quote(mission_id)}"))

    def missions(self) -> Iterator[Mission]:
        """`GET /missions`, every page, newest first."""
        return self._pages("/missions", "missions", Mission)

    def cancel_mission(self, mission_id: str) -> Mission:
        """`DELETE /missions/{id}`."""
        return _typed(Mission, self._call("DELETE", f"/missions/{urllib.parse.quote(mission_id)}"))

    def report(self, mission_id: str) -> Dict[str, Any]:
        """`GET /missions/{id}/report`: metrics, per-class accuracy, every flagged element with its
        fine views (`flagged`, each with `task` and `element`) and the planted defects missed."""
        return self._call("GET", f"/missions/{urllib.parse.quote(mission_id)}/report")

    def shots(self, mission_id: str) -> List[Shot]:
        """`GET /missions/{id}/shots`: every image the UAVs took, in step then UAV order."""
        body = self._call("GET", f"/missions/{urllib.parse.quote(mission_id)}/shots")
        return [_typed(Shot, row) for row in body["shots"]]

    def element_image(self, mission_id: str, task: int, element: int, view: str = "best") -> bytes:
        """`GET /missions/{id}/elements/{task}/{element}/image`: the PNG of a flagged element's best
        accepted fine view (`view="best"`) or of the survey image that flagged it (`"coarse"`)."""
        query = urllib.parse.urlencode({"view": view})
        path = f"/missions/{urllib.parse.quote(mission_id)}/elements/{int(task)}/{int(element)}/image?{query}"
        return self._call("GET", path, accept="image/png")

    def create_job(self, kind: str, spec: Dict[str, Any], idempotency_key: Optional[str] = None) -> Job:
        """`POST /jobs`: `eval`, `report` or `train` with its spec; a retry with the same
        `idempotency_key` returns the first job instead of queuing a second."""
        headers = {"Idempotency-Key": idempotency_key} if idempotency_key else None
        return _typed(Job, self._call("POST", "/jobs", {"kind": kind, "spec": spec}, headers))

    def job(self, job_id: str) -> Job:
        """`GET /jobs/{id}`."""
        return _typed(Job, self._call("GET", f"/jobs/{urllib.parse.quote(job_id)}"))

    def jobs(self) -> Iterator[Job]:
        """`GET /jobs`, every page, newest first."""
        return self._pages("/jobs", "jobs", Job)
