"""bench scorer's speed figures: settings take turns and the median pass is reported."""

from __future__ import annotations

import services.scorer.bench as bench


def test_speed_settings_take_turns_and_the_median_pass_is_reported(monkeypatch) -> None:
    calls: list[tuple[int, int, int]] = []
    # pass r of setting (t, c) runs at 1000 * (t + c) + a drift that rises pass by pass, with
    # one outlier pass per setting: the median must ignore it, the runs must keep it
    drift = iter([0, 0, 0, 10, 10, 10, 900, 900, 900])

    def fake(model, jobs, threads=1, concurrency=1, part_workers=1):
        calls.append((threads, concurrency, part_workers))
        rate = 1000.0 * (threads + concurrency) + next(drift)
        return {"candidates": 100, "seconds": 100 / rate, "candidates_per_s": rate,
                "torch_threads": threads, "concurrent_requests": concurrency}

    monkeypatch.setattr(bench, "throughput", fake)
    settings = ((1, 1, 1), (2, 1, 1), (1, 2, 2))
    out = bench.throughput_runs(None, [], repeats=3, settings=settings)
    assert calls == list(settings) * 3
    assert [s["candidates_per_s"] for s in out] == [2010.0, 3010.0, 3010.0]
    assert out[0]["candidates_per_s_runs"] == [2000.0, 2010.0, 2900.0]
    assert out[2]["concurrent_requests"] == 2 and out[2]["repeats"] == 3
    # the median pass's own timing travels with its rate
    assert out[1]["seconds"] == 100 / 3010.0
    assert "2,000-2,900/s over 3 passes" in bench._spread(out[0])
