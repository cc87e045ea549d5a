from __future__ import annotations

import grpc
import pytest
from google.rpc import error_details_pb2, status_pb2

from services.runtime import config
from services.runtime.errors import InvalidArgumentError, NotFoundError, to_rpc_status


def test_typed_env_defaults_and_errors(monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.delenv("ADAVLG_MAPPER_ADDR", raising=False)
    assert config.service_addr("mapper") == "127.0.0.1:50053"
    assert config.listen_port("gateway") == 50050
    assert config.bind_host() == "127.0.0.1"
    monkeypatch.setenv("ADAVLG_MAPPER_ADDR", "mapper:6000")
    assert config.listen_port("mapper") == 6000
    monkeypatch.setenv("ADAVLG_X", "nope")
    with pytest.raises(config.ConfigError, match="ADAVLG_X"):
        config.env_int("ADAVLG_X", 1)
    with pytest.raises(config.ConfigError):
        config.env_bool("ADAVLG_X", True)
    monkeypatch.setenv("ADAVLG_X", "off")
    assert config.env_bool("ADAVLG_X", True) is False


def test_rich_status_carries_field_violations() -> None:
    status = to_rpc_status(InvalidArgumentError.single("cgrs[3].approach", "not a unit vector"),
                           (("x-request-id", "r1"),))
    assert status.code == grpc.StatusCode.INVALID_ARGUMENT
    meta = dict(status.trailing_metadata)
    assert meta["x-request-id"] == "r1"
    parsed = status_pb2.Status.FromString(meta["grpc-status-details-bin"])
    br = error_details_pb2.BadRequest()
    parsed.details[0].Unpack(br)
    assert br.field_violations[0].field == "cgrs[3].approach"
    assert to_rpc_status(NotFoundError("hand 'x'")).code == grpc.StatusCode.NOT_FOUND
    internal = to_rpc_status(RuntimeError("secret path /etc"))
    assert internal.code == grpc.StatusCode.INTERNAL and "secret" not in internal.details
