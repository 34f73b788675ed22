"""Every route has a clean operation id, ``tag-name``: the function names a client generated
from /openapi.json gets (docs/api.md, "Scripting")."""

from __future__ import annotations

from server.app import create_app
from server.settings import Settings


def test_every_operation_id_is_its_tag_and_function_name(tmp_path):
    spec = create_app(Settings(data_dir=tmp_path, viser_port=None)).openapi()
    operations = [(path, method, op) for path, methods in spec["paths"].items() for method, op in methods.items()]
    ids = [op["operationId"] for _, _, op in operations]
    assert len(ids) == len(set(ids)) > 20
    for path, method, op in operations:
        tag, name = op["operationId"].split("-")
        assert tag == op["tags"][0] and name.isidentifier(), (path, method, op["operationId"])
    assert {"cpgs-patch_cpg", "state-state", "run-clear_estop"} <= set(ids)
