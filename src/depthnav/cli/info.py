"""``depthnav info``: what a ROS bag (or a depth folder) holds and what depthnav would use."""

from __future__ import annotations

import argparse
import json

__all__ = ["register", "run"]


def register(sub: argparse._SubParsersAction) -> None:
    """Add the ``depthnav info`` subcommand, with its options and :func:`run` as its handler,
    to ``sub`` (the subparsers of the ``depthnav`` parser)."""
    p = sub.add_parser(
        "info",
        help="list a bag's topics, types, counts, rates and depth/camera pairs",
        description="Open a ROS 1 .bag, a ROS 2 bag folder, a .db3 or an .mcap read-only and "
        "list its topics (type, message count, mean rate), custom or unknown message types, "
        "and the depth streams with the camera info each pairs with ('*' marks the one "
        "'depthnav scan' uses without --topic).  Image folders are described too.",
        epilog="example: depthnav info run.bag\n         depthnav info rosbag2_folder/ --json",
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    p.add_argument("inputs", nargs="+", metavar="BAG", help="bag file(s) / folder(s)")
    p.add_argument("--json", action="store_true", help="print JSON instead of a table")
    p.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    """Print what the source of the parsed options ``args`` (a ROS bag or a depth folder)
    holds and what depthnav would use from it.

    Returns
    -------
    int
        The exit status: 0.

    Raises
    ------
    InputError
        When the source is not found or is not a kind depthnav reads.
    """
    from pathlib import Path

    from depthnav.io.bags import is_bag_path, summarize_bag
    from depthnav.io.sources import open_depth_source

    out = []
    for i, path in enumerate(args.inputs):
        p = Path(path)
        if not p.exists():
            from depthnav.core.errors import InputError

            raise InputError(f"not found: {p}")
        if is_bag_path(p):
            s = summarize_bag(p)
            if args.json:
                out.append({
                    "path": s.path, "ros_version": s.ros_version, "storage": s.storage,
                    "compression": s.compression, "start_ns": s.start_ns,
                    "duration_ns": s.duration_ns, "message_count": s.message_count,
                    "topics": [{"topic": t.topic, "type": t.msgtype, "count": t.count,
                                "rate_hz": s.rate_hz(t), "known_type": t.known,
                                "decodable": t.decodable} for t in s.topics],
                    "depth_streams": [{"topic": d.topic, "type": d.msgtype,
                                       "encoding": d.encoding, "count": d.count,
                                       "camera_info": d.camera_info_topic}
                                      for d in s.streams],
                    "selected": s.selected, "notes": s.notes,
                })
            else:
                if i:
                    print()
                print(s.format())
        elif not p.is_dir():
            from depthnav.core.errors import InputError
            from depthnav.io.identify import identify_file

            kind = identify_file(p)  # what the file is, from its header
            if not kind.readable:
                raise InputError(kind.description)
            desc = kind.description
        else:
            with open_depth_source(p) as src:
                desc = src.describe()
        if not is_bag_path(p):
            if args.json:
                out.append({"path": str(p), "description": desc})
            else:
                print(desc)
    if args.json:
        print(json.dumps(out if len(out) != 1 else out[0], indent=2))
    return 0
