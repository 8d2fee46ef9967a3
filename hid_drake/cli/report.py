"""``hid-drake report``: every run under a folder, by experiment, as markdown."""

import sys
from pathlib import Path

from hid_drake.cli.common import HelpFormatter, UserError


def register(sub) -> None:
    p = sub.add_parser("report", help="our numbers next to the paper's (markdown)",
                       description="List every run under ROOT (recursively: each folder with "
                                   "a manifest.json, as the commands write them) under its "
                                   "experiment, with how it ended and our numbers next to the "
                                   "paper's; folders with a summary.json but no manifest are "
                                   "listed as unknown. Prints the markdown and writes it to "
                                   "--output.",
                       formatter_class=HelpFormatter)
    p.add_argument("root", nargs="?", default="hid_drake_output", metavar="ROOT",
                   help="the output root to search (the --output-dir of the runs)")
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
