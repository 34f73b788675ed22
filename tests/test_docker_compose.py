"""docker-compose.yml and the Dockerfile, checked statically (no Docker engine here):
valid YAML, and the commands, ports and volume agree with the real CLI (docs/api.md)."""

from __future__ import annotations

import re
from pathlib import Path

import pytest
import yaml

from server.cli import build_parser
from server.serve import settings_from_args

REPO = Path(__file__).resolve().parent.parent
COMPOSE = yaml.safe_load((REPO / "docker-compose.yml").read_text())
DOCKERFILE = (REPO / "Dockerfile").read_text()


def interpolate(text: str, env: dict[str, str]) -> str:
    """Compose's ${VAR}, ${VAR:-default} and ${VAR:?error} substitution."""

    def sub(m: re.Match) -> str:
        name, op, arg = m.group(1), m.group(2), m.group(3)
        if name in env:
            return env[name]
        if op == ":-":
            return arg
        raise KeyError(f"{name} must be set: {arg}")

    return re.sub(r"\$\{(\w+)(?:(:[-?])([^}]*))?\}", sub, text)


@pytest.mark.parametrize("service", ["sim", "robot"])
def test_service_command_is_a_valid_serve_invocation(service):
    spec = COMPOSE["services"][service]
    argv = [interpolate(a, {"HEXAPOD_TOKEN": "a-token-of-length"}) for a in spec["command"]]
    settings = settings_from_args(build_parser().parse_args(argv))
    assert settings.host == "0.0.0.0" and settings.token == "a-token-of-length"
    assert settings.viser_host == "0.0.0.0"  # in the container; published on loopback below
    published = {int(p.split(":")[-1]) for p in spec["ports"]}
    assert published == {settings.port, settings.viser_port} == {8000, 8080}
    # Published on the host's loopback only.
    assert all(p.startswith("127.0.0.1:") for p in spec["ports"])
    (volume,) = spec["volumes"]
    assert volume.split(":")[1] == str(settings.data_dir) == "/data"
    assert volume.split(":")[0] in COMPOSE["volumes"]
    assert settings.backend == service.replace("robot", "mboard")


def test_the_token_is_required_by_compose():
    arg = next(a for a in COMPOSE["services"]["sim"]["command"] if a.startswith("--token"))
    with pytest.raises(KeyError, match="HEXAPOD_TOKEN"):
        interpolate(arg, {})


def test_robot_service_maps_the_serial_device_it_opens():
    spec = COMPOSE["services"]["robot"]
    assert spec["profiles"] == ["robot"]
    (mapping,) = spec["devices"]
    host, container = interpolate(mapping, {}).split(":")
    assert host == "/dev/ttyUSB0"
    argv = [interpolate(a, {"HEXAPOD_TOKEN": "a-token-of-length"}) for a in spec["command"]]
    assert settings_from_args(build_parser().parse_args(argv)).device == container


def test_dockerfile_agrees_with_compose_and_cli():
    assert re.search(r"^EXPOSE 8000 8080$", DOCKERFILE, re.M)
    assert 'ENTRYPOINT ["hexapod-cpg"]' in DOCKERFILE
    assert re.search(r"^VOLUME /data$", DOCKERFILE, re.M)
    cmd = re.search(r"^CMD (\[.*\])$", DOCKERFILE, re.M).group(1)
    argv = yaml.safe_load(cmd)
    args = build_parser().parse_args(argv)
    assert args.host == args.viser_host == "0.0.0.0" and str(args.data_dir) == "/data"
    # Every path the image copies exists in the repository.
    for src in re.findall(r"^COPY (.+) \S+$", DOCKERFILE, re.M):
        for path in src.split():
            assert (REPO / path).exists(), path
    # The healthcheck asks the API the server really has.
    assert "http://127.0.0.1:8000/api/health" in DOCKERFILE
