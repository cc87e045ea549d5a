"""The Kubernetes manifests (deploy/k8s) are valid objects and agree with the runtime's
configuration: commands, ports, health-check names, addresses, replicas behind headless
Services."""

from __future__ import annotations

from pathlib import Path
from typing import Any

import pytest
import yaml

from services.runtime.config import (
    DEFAULT_GATEWAY_HTTP_PORT,
    DEFAULT_GRPC_PORTS,
    DEFAULT_METRICS_PORTS,
    GRPC_SERVICE_NAMES,
    SERVICE_NAMES,
)
from tests.helpers import ROOT

K8S = ROOT / "deploy" / "k8s"
REPLICATED = ("perception", "scorer")  # DESIGN.md §8: replicas behind headless Services
K8S_VERSION = "1.30.0"


def _docs() -> list[dict[str, Any]]:
    kustomization = yaml.safe_load((K8S / "kustomization.yaml").read_text())
    return [d for f in kustomization["resources"]
            for d in yaml.safe_load_all((K8S / f).read_text()) if d]


def _objects(kind: str) -> dict[str, dict[str, Any]]:
    return {d["metadata"]["name"]: d for d in _docs() if d["kind"] == kind}


def test_every_manifest_is_listed_and_every_listed_one_exists() -> None:
    listed = set(yaml.safe_load((K8S / "kustomization.yaml").read_text())["resources"])
    present = {p.name for p in K8S.glob("*.yaml")} - {"kustomization.yaml"}
    assert listed == present


def test_every_object_is_a_valid_kubernetes_object() -> None:
    kv = pytest.importorskip("kubernetes_validate")
    for doc in _docs():
        kv.validate(doc, K8S_VERSION, strict=True)
    bad = {**_objects("Deployment")["scorer"], "spec": {
        **_objects("Deployment")["scorer"]["spec"], "replicaz": 2}}
    with pytest.raises(kv.ValidationError):  # the check can fail: a misspelt field
        kv.validate(bad, K8S_VERSION, strict=True)


@pytest.mark.parametrize("name", SERVICE_NAMES)
def test_each_service_runs_its_module_on_its_ports_with_health_probes(name: str) -> None:
    deployment, service = _objects("Deployment")[name], _objects("Service")[name]
    (container,) = deployment["spec"]["template"]["spec"]["containers"]
    assert container["command"] == ["python", "-m", f"services.{name}"]
    ports = {p["name"]: p["containerPort"] for p in container["ports"]}
    assert ports["grpc"] == DEFAULT_GRPC_PORTS[name]
    if name == "gateway":
        assert ports["http"] == DEFAULT_GATEWAY_HTTP_PORT
        assert container["readinessProbe"]["httpGet"]["path"] == "/readyz"
    else:
        assert ports["metrics"] == DEFAULT_METRICS_PORTS[name]
        for probe in ("startupProbe", "readinessProbe"):
            assert container[probe]["grpc"] == {"port": DEFAULT_GRPC_PORTS[name],
                                                "service": GRPC_SERVICE_NAMES[name]}
        assert container["livenessProbe"]["grpc"]["port"] == DEFAULT_GRPC_PORTS[name]
    assert {p["port"] for p in service["spec"]["ports"]} == set(ports.values())
    assert service["spec"]["selector"] == deployment["spec"]["selector"]["matchLabels"]
    assert container["envFrom"] == [{"configMapRef": {"name": "adavlg-config"}}]


def test_addresses_name_the_services_and_replicas_are_balanced() -> None:
    config = _objects("ConfigMap")["adavlg-config"]["data"]
    for name in SERVICE_NAMES:
        addr = config[f"ADAVLG_{name.upper()}_ADDR"]
        host, port = addr.removeprefix("dns:///").rsplit(":", 1)
        assert (host, int(port)) == (name, DEFAULT_GRPC_PORTS[name])
        replicated = name in REPLICATED
        assert addr.startswith("dns:///") == replicated
        assert (_objects("Service")[name]["spec"].get("clusterIP") == "None") == replicated
        assert (_objects("Deployment")[name]["spec"]["replicas"] >= 2) == replicated
    assert config["ADAVLG_BIND_HOST"] == "0.0.0.0"


def test_every_setting_in_the_config_map_is_one_the_code_reads() -> None:
    source = "\n".join(p.read_text() for p in Path(ROOT / "services").rglob("*.py"))
    env_names = [*_objects("ConfigMap")["adavlg-config"]["data"],
                 *(e["name"] for d in _objects("Deployment").values()
                   for c in d["spec"]["template"]["spec"]["containers"] for e in c.get("env", []))]
    built = {f"ADAVLG_{name.upper()}_ADDR" for name in SERVICE_NAMES}  # service_addr()
    for key in env_names:
        assert key in built or f'"{key}"' in source, f"{key}: no code reads it"
