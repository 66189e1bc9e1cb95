r"""Entry point of Fig. 5.3 (see `curves.py`).

python -m chapters.ch5_shield.fig5_3 --data results/quick/ch5/fig5_3.csv --out figures/fig5_3.pdf \
    --budget quick --budget-file workflow/config.yaml
"""

from __future__ import annotations

from chapters.ch5_shield.curves import main as curves_main


def main(argv: list[str] | None = None) -> None:
    import sys

    curves_main(["--figure", "fig5_3", *(sys.argv[1:] if argv is None else argv)])


if __name__ == "__main__":
    main()
