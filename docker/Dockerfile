# The HTTP planning service. Build from the repository root:
#   docker build -f docker/Dockerfile -t handover-planner .
#   docker run --rm -p 8000:8000 handover-planner
FROM python:3.11-slim

ENV PYTHONDONTWRITEBYTECODE=1 \
    PYTHONUNBUFFERED=1 \
    PIP_NO_CACHE_DIR=1 \
    PIP_DISABLE_PIP_VERSION_CHECK=1 \
    NUMBA_CACHE_DIR=/var/cache/handover-numba \
    NUMBA_CPU_NAME=generic

# The CPU wheel first, from PyTorch's index: PyPI's Linux torch is a CUDA build of several GB. The server
# extra's torch>=2.4 is then satisfied and installs nothing more.
RUN pip install torch==2.13.0 --index-url https://download.pytorch.org/whl/cpu

WORKDIR /app
COPY pyproject.toml README.md ./
COPY capsules ./capsules
COPY kinematics ./kinematics
COPY service ./service
COPY clients ./clients
# Serving only: the studies' SciPy and matplotlib (the `studies` extra) stay out of the image.
RUN pip install ".[server]" && useradd --create-home --uid 10001 handover
# The closed forms' and the planner's Numba kernels, compiled into a cache the service's user owns (and group 0,
# for platforms that run images as an arbitrary user in that group): without it every container start would
# compile them again (~10 s, and seconds more in the first plans) where the user cannot write beside the
# installed sources. From /, so that the installed package is compiled (Numba's cache is keyed by the source
# file), not /app's copy; for a generic x86-64 (NUMBA_CPU_NAME), as the cache is keyed by the CPU too and the
# image runs on other CPUs than the one that built it. A read-only container compiles them in memory at each
# start instead (kinematics.compiled).
RUN cd / && python -c "import kinematics; kinematics.compile_kernels()" \
    && python -c "from service.runtime.planning import compile_planner; compile_planner()" \
    && chown -R handover:0 /var/cache/handover-numba && chmod -R g=u /var/cache/handover-numba

USER handover
EXPOSE 8000
HEALTHCHECK --interval=30s --timeout=5s --start-period=30s --retries=3 \
    CMD ["python", "-c", "import urllib.request; urllib.request.urlopen('http://127.0.0.1:8000/healthz', timeout=4)"]
CMD ["handover", "serve", "--host", "0.0.0.0"]
