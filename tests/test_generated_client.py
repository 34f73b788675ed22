"""A client generated from ``/openapi.json`` (openapi-python-client) drives a real server,
with the operation ids as its function names (docs/api.md, "Scripting")."""

from __future__ import annotations

import importlib
import shutil
import subprocess
import sys

import httpx
from live_server import LiveServer


def test_a_generated_client_patches_a_cpg_and_reads_the_state(tmp_path):
    with LiveServer(tmp_path / "data", token="scripting-token") as server:
        spec = tmp_path / "openapi.json"
        spec.write_text(httpx.get(server.url + "/openapi.json", timeout=10).text)
        subprocess.run([shutil.which("openapi-python-client"), "generate", "--path", str(spec),
                        "--output-path", str(tmp_path / "hexapod_client"), "--meta", "none"],
                       check=True, capture_output=True, timeout=120)
        sys.path.insert(0, str(tmp_path))
        try:
            package = importlib.import_module("hexapod_client")
            cpgs_patch_cpg = importlib.import_module("hexapod_client.api.cpgs.cpgs_patch_cpg")
            state_state = importlib.import_module("hexapod_client.api.state.state_state")
            models = importlib.import_module("hexapod_client.models")
            client = package.AuthenticatedClient(base_url=server.url, token=server.token)
            ack = cpgs_patch_cpg.sync(1, client=client, body=models.CpgPatch(period=5, synchronized=False))
            assert isinstance(ack, models.Ack) and ack.ok
            state = state_state.sync(client=client)
            assert state.cpgs[1].period == 5 and state.cpgs[1].synchronized is False
        finally:
            sys.path.remove(str(tmp_path))
            for name in [m for m in sys.modules if m == "hexapod_client" or m.startswith("hexapod_client.")]:
                del sys.modules[name]
