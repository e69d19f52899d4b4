"""The one checker of the whole-system scripts' reports: each assertion prints "ok   ..." or
"FAIL ...", and the script exits 1 if any failed.

    from report_checks import need, done
    need(rc == 0, "cdhd-launch exit 0 (exit %d)" % rc)
    done()
"""
import sys

failed = []


def need(cond, what):
    """Prints the assertion `what` as ok or FAIL; a failed one makes done() exit 1."""
    print(("ok   " if cond else "FAIL ") + what)
    if not cond:
        failed.append(what)


def done():
    """Exits 0 if every need() held, else 1."""
    sys.exit(1 if failed else 0)
