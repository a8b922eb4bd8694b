# One image per role, installed from this checkout (not PyPI):
#   docker build -f deploy/Dockerfile --build-arg EXTRAS=groundstation -t pi-swarm-groundstation .
#   EXTRAS = groundstation | agent | web (comma-separate several)
# No Zenoh config or secret is baked in: every container mounts its own process's
# config at run time (deploy/compose.yaml).
FROM python:3.11-slim
ARG EXTRAS=groundstation
COPY . /src
RUN pip install --no-cache-dir "/src[${EXTRAS}]" \
    && rm -rf /src \
    && useradd --system --uid 10001 --home-dir /var/lib/pi-swarm --create-home pi-swarm \
    && install -d -m 1777 /var/lib/pi-swarm/missions
# Any uid may run it (compose's PI_SWARM_UID, to read a site's 0600 files);
# numba's compiled kernels and the recordings go where any uid may write.
ENV NUMBA_CACHE_DIR=/tmp/numba-cache \
    OMP_WAIT_POLICY=passive
USER pi-swarm
WORKDIR /var/lib/pi-swarm
