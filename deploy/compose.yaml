# A whole pi-swarm on one host: the Zenoh router with access control per process,
# the ground station, three simulated vehicle agents and the operator UI, all
# built from this checkout (deploy/Dockerfile). See deploy/README.md:
#
#   groundstation deploy init ~/pi-swarm-site --vehicles uav-01,uav-02,uav-03 \
#       --install-dir /etc/pi-swarm/zenoh --api-host groundstation
#   export PI_SWARM_SITE=~/pi-swarm-site PI_SWARM_UID=$(id -u) \
#       PI_SWARM_API_TOKEN=$(python3 -c 'import secrets; print(secrets.token_urlsafe(32))')
#   docker compose -f deploy/compose.yaml up --build
#
# Without PI_SWARM_SITE compose refuses to start: it never falls back to the
# placeholder examples of deploy/zenoh (CHANGE-ME passwords on an exposed router
# port). Everything speaks TLS: Zenoh with mutual TLS (each service mounts only
# its own process's config, certificate and key, and the CA's certificate) and
# the REST API over HTTPS (its certificate names the host "groundstation"). More
# agents: deploy init with more --vehicles, then copy an agent service and change
# its id in five places.
name: pi-swarm

x-groundstation-image: &groundstation-image
  build: { context: .., dockerfile: deploy/Dockerfile, args: { EXTRAS: groundstation } }
  image: pi-swarm-groundstation
  user: "${PI_SWARM_UID:-10001}"
  restart: unless-stopped

x-agent: &agent
  build: { context: .., dockerfile: deploy/Dockerfile, args: { EXTRAS: agent } }
  image: pi-swarm-agent
  user: "${PI_SWARM_UID:-10001}"
  depends_on: [router]
  restart: unless-stopped

services:
  router:
    <<: *groundstation-image
    command: groundstation router --zenoh-config /etc/pi-swarm/zenoh/router.json5
    ports: ["7447:7447"]
    volumes:
      - ${PI_SWARM_SITE:?groundstation deploy init a site and export PI_SWARM_SITE}/router.json5:/etc/pi-swarm/zenoh/router.json5:ro
      - ${PI_SWARM_SITE:?groundstation deploy init a site and export PI_SWARM_SITE}/router.pem:/etc/pi-swarm/zenoh/router.pem:ro
      - ${PI_SWARM_SITE:?groundstation deploy init a site and export PI_SWARM_SITE}/router.key:/etc/pi-swarm/zenoh/router.key:ro
      - ${PI_SWARM_SITE:?groundstation deploy init a site and export PI_SWARM_SITE}/ca.pem:/etc/pi-swarm/zenoh/ca.pem:ro

  groundstation:
    <<: *groundstation-image
    command: >-
      groundstation serve --host 0.0.0.0
      --zenoh-config /etc/pi-swarm/zenoh/groundstation.json5
    environment:
      GS_API_TOKEN: ${PI_SWARM_API_TOKEN:?export PI_SWARM_API_TOKEN (see deploy/README.md)}
      GS_RECORDINGS_DIR: /var/lib/pi-swarm/missions
      GS_API_TLS_CERT_FILE: /etc/pi-swarm/zenoh/api.pem
      GS_API_TLS_KEY_FILE: /etc/pi-swarm/zenoh/api.key
    depends_on: [router]
    ports: ["8000:8000"]
    volumes:
      - ${PI_SWARM_SITE:?groundstation deploy init a site and export PI_SWARM_SITE}/groundstation.json5:/etc/pi-swarm/zenoh/groundstation.json5:ro
      - ${PI_SWARM_SITE:?groundstation deploy init a site and export PI_SWARM_SITE}/gs.pem:/etc/pi-swarm/zenoh/gs.pem:ro
      - ${PI_SWARM_SITE:?groundstation deploy init a site and export PI_SWARM_SITE}/gs.key:/etc/pi-swarm/zenoh/gs.key:ro
      - ${PI_SWARM_SITE:?groundstation deploy init a site and export PI_SWARM_SITE}/ca.pem:/etc/pi-swarm/zenoh/ca.pem:ro
      - ${PI_SWARM_SITE:?groundstation deploy init a site and export PI_SWARM_SITE}/api.pem:/etc/pi-swarm/zenoh/api.pem:ro
      - ${PI_SWARM_SITE:?groundstation deploy init a site and export PI_SWARM_SITE}/api.key:/etc/pi-swarm/zenoh/api.key:ro
      - missions:/var/lib/pi-swarm/missions

  agent-uav-01:
    <<: *agent
    command: >-
      vehicle-agent --id uav-01 --backend sim
      --zenoh-config /etc/pi-swarm/zenoh/agent-uav-01.json5
    volumes:
      - ${PI_SWARM_SITE:?groundstation deploy init a site and export PI_SWARM_SITE}/agent-uav-01.json5:/etc/pi-swarm/zenoh/agent-uav-01.json5:ro
      - ${PI_SWARM_SITE:?groundstation deploy init a site and export PI_SWARM_SITE}/uav-01.pem:/etc/pi-swarm/zenoh/uav-01.pem:ro
      - ${PI_SWARM_SITE:?groundstation deploy init a site and export PI_SWARM_SITE}/uav-01.key:/etc/pi-swarm/zenoh/uav-01.key:ro
      - ${PI_SWARM_SITE:?groundstation deploy init a site and export PI_SWARM_SITE}/ca.pem:/etc/pi-swarm/zenoh/ca.pem:ro

  agent-uav-02:
    <<: *agent
    command: >-
      vehicle-agent --id uav-02 --backend sim
      --zenoh-config /etc/pi-swarm/zenoh/agent-uav-02.json5
    volumes:
      - ${PI_SWARM_SITE:?groundstation deploy init a site and export PI_SWARM_SITE}/agent-uav-02.json5:/etc/pi-swarm/zenoh/agent-uav-02.json5:ro
      - ${PI_SWARM_SITE:?groundstation deploy init a site and export PI_SWARM_SITE}/uav-02.pem:/etc/pi-swarm/zenoh/uav-02.pem:ro
      - ${PI_SWARM_SITE:?groundstation deploy init a site and export PI_SWARM_SITE}/uav-02.key:/etc/pi-swarm/zenoh/uav-02.key:ro
      - ${PI_SWARM_SITE:?groundstation deploy init a site and export PI_SWARM_SITE}/ca.pem:/etc/pi-swarm/zenoh/ca.pem:ro

  agent-uav-03:
    <<: *agent
    command: >-
      vehicle-agent --id uav-03 --backend sim
      --zenoh-config /etc/pi-swarm/zenoh/agent-uav-03.json5
    volumes:
      - ${PI_SWARM_SITE:?groundstation deploy init a site and export PI_SWARM_SITE}/agent-uav-03.json5:/etc/pi-swarm/zenoh/agent-uav-03.json5:ro
      - ${PI_SWARM_SITE:?groundstation deploy init a site and export PI_SWARM_SITE}/uav-03.pem:/etc/pi-swarm/zenoh/uav-03.pem:ro
      - ${PI_SWARM_SITE:?groundstation deploy init a site and export PI_SWARM_SITE}/uav-03.key:/etc/pi-swarm/zenoh/uav-03.key:ro
      - ${PI_SWARM_SITE:?groundstation deploy init a site and export PI_SWARM_SITE}/ca.pem:/etc/pi-swarm/zenoh/ca.pem:ro

  web:
    build: { context: .., dockerfile: deploy/Dockerfile, args: { EXTRAS: web } }
    image: pi-swarm-web
    user: "${PI_SWARM_UID:-10001}"
    # read-only on Zenoh (its ACL subject `web`); its controls call the API with
    # each operator's own token, entered in the page: the UI holds none
    command: >-
      python -m web --host 0.0.0.0 --api https://groundstation:8000
      --api-ca /etc/pi-swarm/zenoh/ca.pem
      --zenoh-config /etc/pi-swarm/zenoh/web.json5
    depends_on: [router, groundstation]
    ports: ["8080:8080"]
    restart: unless-stopped
    volumes:
      - ${PI_SWARM_SITE:?groundstation deploy init a site and export PI_SWARM_SITE}/web.json5:/etc/pi-swarm/zenoh/web.json5:ro
      - ${PI_SWARM_SITE:?groundstation deploy init a site and export PI_SWARM_SITE}/web.pem:/etc/pi-swarm/zenoh/web.pem:ro
      - ${PI_SWARM_SITE:?groundstation deploy init a site and export PI_SWARM_SITE}/web.key:/etc/pi-swarm/zenoh/web.key:ro
      - ${PI_SWARM_SITE:?groundstation deploy init a site and export PI_SWARM_SITE}/ca.pem:/etc/pi-swarm/zenoh/ca.pem:ro

volumes:
  missions:
