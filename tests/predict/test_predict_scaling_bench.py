"""The ``prediction-scaling`` benchmark in quick mode (the 2-link chain): well formed, and the
defaults reach the best objective any row found (no timing asserted)."""

from equipoise.bench import BENCHMARKS, run_benchmark


def test_prediction_scaling_quick_table():
    assert "prediction-scaling" in BENCHMARKS
    t = run_benchmark("prediction-scaling", quick=True)
    rows = {r[1]: r for r in t.rows}
    assert set(rows) == {"predict (defaults)", "predict, explore=None", "predict, explore=None, fatrop",
                         "plain CasADi Opti + ABA"}
    assert all(r[0] == 2 and r[6] == "Solve_Succeeded" for r in t.rows)
    best = rows["predict (defaults)"][7]
    assert rows["predict (defaults)"][5] <= best * (1 + 1e-6)
    assert any("load average" in n for n in t.notes)
    # FATROP from the same start reaches IPOPT's optimum
    assert abs(rows["predict, explore=None, fatrop"][5] / rows["predict, explore=None"][5] - 1) < 1e-9
    assert any("FATROP" in n and "ms" in n for n in t.notes)
