# One image per role, all from the PyPI package `pi-swarm`:
#   docker build --build-arg EXTRAS=groundstation -t pi-swarm-groundstation deploy/
#   EXTRAS = groundstation | agent | web (comma-separate several)
FROM python:3.11-slim
ARG EXTRAS=groundstation
ARG VERSION=
RUN pip install --no-cache-dir "pi-swarm[${EXTRAS}]${VERSION:+==${VERSION}}" \
    && useradd --system --home /var/lib/pi-swarm pi-swarm
COPY zenoh/ /etc/pi-swarm/zenoh/
USER pi-swarm
WORKDIR /var/lib/pi-swarm
