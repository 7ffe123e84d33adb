"""Subcommands ``paper`` and ``compare-arms``: the paper's simulation (section 5.1, the
testbed of 5.2, Fig. 10a's dual-arm reading) and the single- against dual-arm comparison (:mod:`impulsekit.studies`)."""

from __future__ import annotations

import sys
from pathlib import Path

from impulsekit.cli.common import emit_json, out_dir
from impulsekit.core.atomic import MARKER, atomic_directory
from impulsekit.core.destination import check_folder_ours, record_outputs


def cmd_paper(args) -> int:
    from impulsekit.studies.paper import report, run_paper

    out = out_dir(args, create=False) or Path("paper_out")

    def progress(msg: str) -> None:
        if not args.json:
            print(f"  {msg}", file=sys.stderr, flush=True)

    # all or nothing: the run fills a staging folder that replaces the destination whole at the
    # end; a failure, Ctrl-C or SIGTERM leaves the destination as it was
    with atomic_directory(out, check=lambda p: check_folder_ours(p, "--out")) as tmp:
        summary = run_paper(tmp, progress=progress, step=args.step)
        record_outputs(sorted(p for p in tmp.iterdir() if p.is_file() and p.name != MARKER))
    if args.json:
        emit_json({k: v for k, v in summary.items() if k in ("posture_policy", "lower_over_upper", "hard_over_soft", "best_stroke_y", "findings", "seconds")}
                  | {"summary": str(out / "summary.json")})
        return 0
    print(report(summary))
    print(f"figures, CSV files and summary.json in {out}/")
    return 0


def cmd_compare_arms(args) -> int:
    from impulsekit.studies.dual import compare, table

    out = out_dir(args)
    res = compare(out, policy=args.policy or "straight_wrist", step=args.step)
    if args.json:
        from impulsekit.cli.common import workpiece_json

        emit_json(res | {"workpieces": {m: workpiece_json(m) for m in res.get("materials", {})}})
        return 0
    print(table(res))
    if out:
        print(f"figure, CSV files and single_vs_dual_arm.json in {out}/")
    return 0


def register(sub) -> None:
    """Add the ``compare-arms`` and ``paper`` subcommands.

    Parameters
    ----------
    sub : argparse._SubParsersAction
        The top-level parser's subcommands.
    """
    ca_ = sub.add_parser("compare-arms", help="single-arm vs dual-arm sawing over the paper's workspace",
                         description="F_imp of human_arm and dual_arm (two arms on one saw) over the test workspace, soft, hard and a wall; "
                         "the left arm takes the single arm's posture, the right arm follows from the closure.")
    ca_.add_argument("--policy", metavar="POLICY", help="the single (left) arm's posture policy (default straight_wrist)")
    ca_.add_argument("--step", type=float, default=0.01, metavar="M", help="grid step, m (default 0.01)")
    ca_.add_argument("--out", metavar="DIR", help="write the figure, CSV and JSON into DIR")
    ca_.add_argument("--json", action="store_true", help="print one JSON object on stdout (its schema: impulsekit/schemas/compare-arms.schema.json)")
    ca_.set_defaults(func=cmd_compare_arms)

    pa = sub.add_parser("paper", help="the paper's simulation: figures, table, summary.json",
                        description="Reproduce section 5 (Figs. 5, 6, 7, 9a, and 10a under both its readings: the single-arm testbed "
                        "and the bundled dual arm) from the bundled models and check the findings; finding (d) at Fig. 7's own points "
                        "under the posture policies that reach them. summary.json lists each figure with its file, policy and what differs "
                        "from the paper's setup.")
    pa.add_argument("--out", metavar="DIR", help="output directory (default paper_out/)")
    pa.add_argument("--step", type=float, metavar="M",
                    help="grid step of the human arm's workspace maps, m (default 0.01, the paper's grid; 0.02 gives the same verdicts faster)")
    pa.add_argument("--json", action="store_true", help="print the headline numbers as one JSON object (its schema: impulsekit/schemas/paper.schema.json)")
    pa.set_defaults(func=cmd_paper)
