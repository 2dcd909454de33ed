"""examples/notebooks/leg1.ipynb runs headless (nbclient + ipykernel) without an error: it solves
leg 1 with hsv.solve, plots it with matplotlib, reads the MCAP back with hsv.read_mcap and asserts
the leg-1 proof targets in its last cell."""

import base64

import nbformat
from nbclient import NotebookClient

from conftest import REPO

NOTEBOOK = REPO / "examples" / "notebooks" / "leg1.ipynb"


def test_leg1_notebook_executes():
    nb = nbformat.read(NOTEBOOK, as_version=4)
    client = NotebookClient(
        nb,
        timeout=600,  # per cell; leg 1 takes seconds
        kernel_name="python3",
        resources={"metadata": {"path": str(NOTEBOOK.parent)}},
    )
    client.execute()  # raises CellExecutionError on any error
    outputs = [o for cell in nb.cells if cell.cell_type == "code" for o in cell.outputs]
    assert not [o for o in outputs if o.output_type == "error"]
    text = "".join(o.get("text", "") for o in outputs if o.output_type == "stream")
    assert "converged        True" in text
    assert "leg 1 targets met" in text
    # the two figure cells drew PNGs
    pngs = [o["data"]["image/png"] for o in outputs if o.output_type == "display_data" and "image/png" in o.get("data", {})]
    assert len(pngs) >= 2
    assert all(base64.b64decode(p)[:8] == b"\x89PNG\r\n\x1a\n" for p in pngs)


ASCENT = REPO / "examples" / "notebooks" / "ascent.ipynb"


def test_ascent_notebook_executes():
    """examples/notebooks/ascent.ipynb: vehicle and tables, legs 1-2 solved with hsv.solve, the
    seed's figures, and the legs' proof targets asserted in its last cell."""
    nb = nbformat.read(ASCENT, as_version=4)
    client = NotebookClient(
        nb,
        timeout=900,  # per cell; legs 1 and 2 take about 10 s on a quiet 2-core machine
        kernel_name="python3",
        resources={"metadata": {"path": str(ASCENT.parent)}},
    )
    client.execute()
    outputs = [o for cell in nb.cells if cell.cell_type == "code" for o in cell.outputs]
    assert not [o for o in outputs if o.output_type == "error"]
    text = "".join(o.get("text", "") for o in outputs if o.output_type == "stream")
    assert "legs 1-2 targets met" in text
    pngs = [o["data"]["image/png"] for o in outputs if o.output_type == "display_data" and "image/png" in o.get("data", {})]
    assert len(pngs) >= 2
