"""Container health check: exit 0 when the COLMAS editor answers HTTP at $COLMAS_HEALTH_URL, else 1.

Used by the Dockerfile's HEALTHCHECK (standard library only, no shell, no curl in the image)."""

from __future__ import annotations

import os
import sys
import urllib.error
import urllib.request

URL = os.environ.get("COLMAS_HEALTH_URL", "http://127.0.0.1:8080/")


def main() -> int:
    try:
        with urllib.request.urlopen(URL, timeout=4) as response:
            ok = 200 <= response.status < 400
    except (urllib.error.URLError, OSError) as exc:
        print(f"unhealthy: {URL}: {exc}", file=sys.stderr)
        return 1
    print(f"healthy: {URL}" if ok else f"unhealthy: {URL}: HTTP {response.status}", file=sys.stderr)
    return 0 if ok else 1


if __name__ == "__main__":
    sys.exit(main())
