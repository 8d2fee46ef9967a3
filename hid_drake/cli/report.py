"""``hid-drake report``: the latest summaries under a folder as one markdown table."""

import sys
from pathlib import Path

from hid_drake.cli.common import HelpFormatter, UserError


def register(sub) -> None:
    p = sub.add_parser("report", help="our numbers next to the paper's (markdown)",
                       description="Collect the latest summary.json of every experiment under "
                                   "ROOT (recursively) into one markdown table of our numbers "
                                   "next to the paper's; print it and write it to --output.",
                       formatter_class=HelpFormatter)
    p.add_argument("root", nargs="?", default="hid_drake_output", metavar="ROOT",
                   help="the output root to search")
    p.add_argument("--output", metavar="FILE", help="also write the report here "
                                                    "(default: ROOT/report.md)")
    p.set_defaults(run=run)


def run(args) -> int:
    from hid_drake.experiments.report import report_markdown
    root = Path(args.root).expanduser()
    if not root.is_dir():
        raise UserError(f"ROOT {args.root}: not a directory")
    text = report_markdown(args.root)
    output = Path(args.output).expanduser() if args.output else root / "report.md"
    try:
        output.write_text(text)
    except OSError as e:
        raise UserError(f"--output {output}: not writable ({e.strerror or e})") from None
    print(text, end="")
    print(f"wrote: {output}", file=sys.stderr)
    return 0
