"""The contract at the edge: strict JSON types, bodies that are not JSON, too deep, too
big, or hold numbers Python will not read: each a problem with a 4xx, never a 500."""

from __future__ import annotations

import pytest
from _station_helpers import assert_problem
from fastapi.testclient import TestClient
from openapi_spec_validator import validate as validate_openapi

JSON = {"content-type": "application/json"}


@pytest.mark.parametrize(
    ("path", "body", "field"),
    [
        ("/api/v1/joints", {"angles_deg": {"stage1_pitch": "30"}}, "angles_deg.stage1_pitch"),
        ("/api/v1/target", {"x_ft": "25", "y_ft": 0, "z_ft": 10}, "x_ft"),
        ("/api/v1/speed", {"speed_scale": True}, "speed_scale"),
        ("/api/v1/mode", {"mode": 1}, "mode"),
    ],
)
def test_strings_and_booleans_are_not_numbers(
    client: TestClient, path: str, body: dict, field: str
) -> None:
    client.put("/api/v1/mode", json={"mode": "teleop"})
    problem = assert_problem(client.put(path, json=body), 422)
    assert any(".".join(str(p) for p in e["loc"]).endswith(field) for e in problem["errors"])


def test_a_boolean_flag_and_an_integer_seed_are_strict(client: TestClient) -> None:
    assert_problem(client.post("/api/v1/ik", json={"points_ft": [[25, 0, 10]], "refine": 1}), 422)
    body = {"name": "strict", "grid": {"kind": "plane", "spacing_ft": 7}, "seed": "3"}
    assert_problem(client.post("/api/v1/training-jobs", json=body), 422, "seed")
    # Integers are numbers: 25 is as good as 25.0.
    ok = client.post("/api/v1/ik", json={"points_ft": [[25, 0, 10]]})
    assert ok.status_code == 200


def test_a_body_nested_too_deep_is_a_422_problem(client: TestClient) -> None:
    nested: dict = {}
    inner = nested
    for _ in range(256):
        inner["a"] = {}
        inner = inner["a"]
    body = {"name": "deep", "grid": {"kind": "plane", "spacing_ft": 7}, "settings": nested}
    response = client.post("/api/v1/training-jobs", json=body)
    problem = assert_problem(response, 422, "deeper than 32 levels")
    assert problem["type"] == "urn:emma:problem:invalid-body"


def test_an_integer_of_too_many_digits_is_a_422_problem(client: TestClient) -> None:
    content = '{"speed_scale": ' + "9" * 4301 + "}"
    response = client.put("/api/v1/speed", content=content, headers=JSON)
    assert_problem(response, 422, "not valid JSON")


def test_a_body_that_is_not_utf8_or_not_json_is_a_422_problem(client: TestClient) -> None:
    assert_problem(
        client.put("/api/v1/mode", content=b'{"mode": "\xff"}', headers=JSON), 422, "UTF-8"
    )
    assert_problem(
        client.put("/api/v1/mode", content=b"{mode:", headers=JSON), 422, "not valid JSON"
    )


def test_a_body_over_its_limit_is_a_413_before_it_is_read(client: TestClient) -> None:
    response = client.put("/api/v1/mode", content=b" " * (64 * 1024 + 1), headers=JSON)
    problem = assert_problem(response, 413, "over this route's limit of 65536 bytes")
    assert problem["type"] == "urn:emma:problem:body-too-large"
    # /ik takes up to 2 MiB (10 000 points); more is refused the same way.
    big = b'{"points_ft": [' + b"[25.0, 0.0, 10.0]," * 130_000 + b"[25.0, 0.0, 10.0]]}"
    assert_problem(client.post("/api/v1/ik", content=big, headers=JSON), 413, "2097152")


def test_nan_is_still_refused_in_the_schemas_words(client: TestClient) -> None:
    response = client.put("/api/v1/speed", content='{"speed_scale": NaN}', headers=JSON)
    assert_problem(response, 422, "finite")


def test_a_wrong_method_names_every_method_of_the_path(client: TestClient) -> None:
    response = client.options("/api/v1/controller/table")
    assert response.status_code == 405 and response.headers["allow"] == "GET, PUT"
    assert client.delete("/api/v1/training-jobs").headers["allow"] == "GET, POST"


def test_the_description_has_the_credentials_and_problems_of_every_operation(
    client: TestClient,
) -> None:
    schema = client.get("/openapi.json").json()
    assert set(schema["components"]["securitySchemes"]) == {"bearer", "session"}
    estop = schema["paths"]["/api/v1/estop"]["post"]
    assert {} in estop["security"]  # open to anyone
    mode = schema["paths"]["/api/v1/mode"]["put"]["responses"]
    assert {"401", "403", "409", "413", "422", "503"} <= set(mode)
    for path, item in schema["paths"].items():
        for method, operation in item.items():
            for status, response in operation["responses"].items():
                if int(status) >= 400:
                    assert list(response["content"]) == ["application/problem+json"], (
                        method,
                        path,
                        status,
                    )
    validate_openapi(schema)  # a valid OpenAPI 3.1 description, by a third-party validator
    created = schema["paths"]["/api/v1/training-jobs"]["post"]["responses"]["202"]
    assert "Location" in created["headers"] and "cancel" in created["links"]
    cancel = schema["paths"]["/api/v1/training-jobs/{job_id}/cancel"]["post"]["responses"]
    assert {"200", "202", "404", "409"} <= set(cancel)
    joints = schema["components"]["schemas"]["JointsIn"]["properties"]["angles_deg"]
    assert joints["properties"]["stage1_pitch"] == {
        "type": "number",
        "minimum": 0.0,
        "maximum": 45.0,
    }
