"""Schemathesis against a live server, from its own OpenAPI document: no 5xx and every
answer conforms to the declared response schema (and media type).

Only the cheap routes: ``/healthz``, ``/v1/schema/scene``, ``POST /v1/simulate`` with a
small synchronous vertex limit and time limit, the job routes on ids that do not exist, and
the Hops metadata. Bounded: a fixed number of examples per route (``MORPH_SCHEMATHESIS_EXAMPLES``,
default 25), derandomized (a fixed seed), a per-example deadline, no shrinking, and no
coverage or stateful phase, so that the run stops by itself in well under a minute.
"""

from __future__ import annotations

import os
import time
from datetime import timedelta

import pytest
import schemathesis
from hypothesis import HealthCheck, Phase, given, settings
from schemathesis.checks import (
    content_type_conformance,
    not_a_server_error,
    response_schema_conformance,
)
from schemathesis.config import SchemathesisConfig
from schemathesis.generation import GenerationMode

from .conftest import LiveServer, tiny

CHECKS = [not_a_server_error, response_schema_conformance, content_type_conformance]

N = int(os.environ.get("MORPH_SCHEMATHESIS_EXAMPLES", "25"))

P, NEG = GenerationMode.POSITIVE, GenerationMode.NEGATIVE
#: the cheap operations (POST /v1/jobs would queue real solves; DELETE /v1/jobs/{id} is the
#: lookup GET does, then a cancel of nothing) and their generation modes: negative data
#: (values the schema forbids) only where something can be forbidden (a body, an enum or a
#: pattern; a path id is any string)
CASES = [
    ("GET", "/healthz", P),
    ("GET", "/v1/schema/scene", P),
    ("POST", "/v1/simulate", P),
    ("POST", "/v1/simulate", NEG),
    ("GET", "/v1/jobs/{job_id}", P),
    ("GET", "/v1/jobs/{job_id}/result", P),
    ("GET", "/v1/jobs/{job_id}/result", NEG),
    ("GET", "/v1/jobs/{job_id}/events", P),
    ("GET", "/hops", P),
    ("GET", "/hops/morph", P),
]


#: queries of the explicit cases (the scene example of the OpenAPI document as the body;
#: a finished job's id as the path's)
EXPLICIT_QUERIES = {
    "/v1/simulate": [{}, {"fields": "status,summary"}, {"format": "glb"}, {"format": "3dm"}],
    "/v1/jobs/{job_id}": [{}],
    "/v1/jobs/{job_id}/result": [{}, {"fields": "summary,mesh"}, {"format": "obj"},
                                 {"format": "ply"}],
    "/v1/jobs/{job_id}/events": [{}],
}


@pytest.fixture(scope="module")
def fuzzed(tmp_path_factory):
    base = tmp_path_factory.mktemp("schemathesis")
    server = LiveServer(base / "data", workers=1, log_path=base / "server.log", env={
        "MORPH_SYNC_MAX_VERTICES": "400",  # a valid scene is a quick solve or a 413
        "MORPH_SYNC_TIMEOUT_S": "10",
        "MORPH_MAX_QUEUED": "2",
    }).start()
    with server.client() as c:  # one finished job, for the explicit cases of the job routes
        job = c.post("/v1/jobs", json=tiny()).json()["id"]
        deadline = time.monotonic() + 60
        while c.get(f"/v1/jobs/{job}").json()["state"] != "done":
            assert time.monotonic() < deadline, "the tiny job did not finish"
            time.sleep(0.05)
    server.job_id = job  # type: ignore[attr-defined]
    yield server
    server.stop()


@pytest.fixture(scope="module")
def api_schema(fuzzed):
    # schemathesis' own pytest loader (schemathesis.pytest.from_fixture) does not run on
    # pytest 9, so each operation gets a plain hypothesis test from its strategy
    config = SchemathesisConfig.from_dict({"seed": 20260101})
    return schemathesis.openapi.from_url(fuzzed.url + "/openapi.json", config=config)


@pytest.mark.parametrize(("method", "path", "mode"), CASES,
                         ids=[f"{m} {p} {g.value}" for m, p, g in CASES])
def test_api_answers_conform_to_the_openapi(api_schema, fuzzed, method, path, mode):
    operation = api_schema[path][method]

    def run(case):
        response = case.call(base_url=fuzzed.url, timeout=30)
        assert response.status_code < 500, (case.method, case.formatted_path,
                                             response.text[:500])
        case.validate_response(response, checks=CHECKS)
        return response

    if mode is P:  # explicit cases that succeed, so that the 200 answers are checked too
        body = operation.definition.raw.get("requestBody", {}).get("content", {}).get(
            "application/json", {}).get("example")
        for query in EXPLICIT_QUERIES.get(path, ()):
            case = operation.Case(query=dict(query), **(
                {"body": body, "media_type": "application/json"} if body is not None else {}),
                path_parameters={"job_id": fuzzed.job_id} if "{job_id}" in path else None)
            assert run(case).status_code == 200, (path, query)

    @given(case=operation.as_strategy(generation_mode=mode))
    @settings(max_examples=N, deadline=timedelta(seconds=20), derandomize=True,
              database=None, phases=[Phase.explicit, Phase.generate],
              suppress_health_check=list(HealthCheck))
    def check(case):
        run(case)

    check()
