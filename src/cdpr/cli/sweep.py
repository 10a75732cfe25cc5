"""``cdpr sweep``: one case (or several side by side) on many perturbed plants
(:func:`cdpr.sweep.run`)."""

from __future__ import annotations

from pathlib import Path

import click

from ._base import CliError, friendly, main

__all__ = ["sweep_cmd"]


@main.command("sweep")
@click.argument("cases", nargs=-1, required=True)
@click.option("--samples", type=int, required=True, help="runs per case, each on its own perturbed plant")
@click.option("--seed", type=int, default=0, show_default=True, help="the sweep's seed (run k draws from (seed, k))")
@click.option("--scheduler", default=None, help="a Dask scheduler's address (tcp://HOST:PORT); default: this machine")
@click.option("--jobs", type=int, default=1, show_default=True, help="worker processes on this machine")
@click.option("--duration", type=float, default=None, help="override each case's duration, s")
@click.option("--out", type=click.Path(file_okay=False), default="out/sweep", show_default=True,
              help="output folder: sweep.csv, sweep.json, sweep.png per case (a folder each when several)")
@click.option("--quiet", is_flag=True, help="no progress bar")
@friendly
def sweep_cmd(cases: tuple[str, ...], samples: int, seed: int, scheduler: str | None, jobs: int,
              duration: float | None, out: str, quiet: bool) -> None:
    """Run each CASE (a case file or a shipped case's name; it must give plant.perturb) --samples
    times, run k on the plant perturbed with the seed (--seed, k): the same numbers in this
    process, in --jobs workers and on a Dask cluster.  Writes the table, the summary and the
    figure (the cases side by side in the first case's figure)."""
    from ..cases import load_case
    from ..sweep import run

    loaded = [load_case(c) for c in cases]
    client = None
    if scheduler is not None:
        try:
            from dask.distributed import Client
        except ImportError:
            raise CliError("--scheduler needs dask[distributed] (pip install 'cdpr[distributed]')") from None
        client = Client(scheduler, timeout=30)
    try:
        results = [run(c, samples, seed, client=client, jobs=jobs, duration=duration, progress=not quiet)
                   for c in loaded]
    finally:
        if client is not None:
            client.close()
    folder = Path(out)
    for k, res in enumerate(results):
        target = folder if len(results) == 1 else folder / res.case
        res.save(target) if k else _save_with(res, results[1:], target)
        s = res.summary()
        click.echo(f"{res.case}: {s['completed']} of {s['runs']} runs completed; peak error median "
                   f"{_mm(s['max_error_m']['q50'])} mm (5-95 %: {_mm(s['max_error_m']['q05'])}-"
                   f"{_mm(s['max_error_m']['q95'])} mm); wrote {target}")


def _mm(x: float | None) -> str:
    return "-" if x is None else f"{1e3 * x:.3g}"


def _save_with(first, others, target: Path) -> None:
    """The first case's files, its figure with the other cases side by side."""
    import matplotlib

    matplotlib.use("Agg")
    first.save(target)
    if others:
        import matplotlib.pyplot as plt

        from .._files import atomic_write_bytes

        fig = first.plot(others)
        import io

        buf = io.BytesIO()
        fig.savefig(buf, dpi=110)
        plt.close(fig)
        atomic_write_bytes(target / "sweep.png", buf.getvalue())
