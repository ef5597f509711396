"""The study/prediction folder report shows what is on disk: every table, figure and data file."""

import json

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402

from equipoise.report.folder import write_folder_report  # noqa: E402
from equipoise.report.plots import save_figure  # noqa: E402


def test_folder_report_embeds_tables_figures_and_links(tmp_path):
    (tmp_path / "errors.csv").write_text("scheme,dt,quantity,max_abs_error\nzoh,0.01,theta1,0.0608306146649322\n")
    (tmp_path / "summary.json").write_text(json.dumps({"status": "success", "schemes": ["zoh"], "dts": [0.01],
                                                       "runs": {"x": {"order": 1.02}}}))
    fig, ax = plt.subplots()
    ax.plot([0, 1], [0, 1])
    save_figure(fig, tmp_path / "convergence.png")
    html = write_folder_report(tmp_path, "a study").read_text()
    assert "0.06083" in html and "errors.csv" in html  # the table, formatted for reading
    assert html.count("data:image/png;base64,") == 1  # the figure, embedded
    assert 'href="summary.json"' in html and 'href="errors.csv"' in html
    assert "schemes" in html and "runs.x.order" in html  # what was run, and the results
    assert "status: success" in html
