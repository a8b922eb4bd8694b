# A whole pi-swarm on one host: a Zenoh router with access control, the ground
# station, three simulated vehicle agents and the operator UI.
#
#   cp deploy/zenoh/credentials.example.txt deploy/zenoh/credentials.txt   # then edit
#   docker compose -f deploy/compose.yaml up --build
#
# Images install the PyPI package `pi-swarm` with the role's extra:
# `[groundstation]` (router, groundstation), `[agent]` (agents), `[web]` (UI).
# More agents: copy an agent service and change its --id.
name: pi-swarm

x-image: &groundstation-image
  build: { context: ., args: { EXTRAS: groundstation } }
  image: pi-swarm-groundstation

x-agent: &agent
  build: { context: ., args: { EXTRAS: agent } }
  image: pi-swarm-agent
  depends_on: [router]
  restart: unless-stopped
  volumes:
    - ./zenoh:/etc/pi-swarm/zenoh:ro

services:
  router:
    <<: *groundstation-image
    command: >-
      groundstation router --listen tcp/0.0.0.0:7447
      --config /etc/pi-swarm/zenoh/router.json5
    ports: ["7447:7447"]
    restart: unless-stopped
    volumes:
      # router.json5 reads /etc/pi-swarm/zenoh/credentials.txt
      - ./zenoh:/etc/pi-swarm/zenoh:ro

  groundstation:
    <<: *groundstation-image
    command: >-
      groundstation serve --connect tcp/router:7447
      --zenoh-config /etc/pi-swarm/zenoh/groundstation.json5
    depends_on: [router]
    ports: ["8000:8000"]
    restart: unless-stopped
    volumes:
      - ./zenoh:/etc/pi-swarm/zenoh:ro

  agent-uav-01:
    <<: *agent
    command: >-
      vehicle-agent --id uav-01 --backend sim --connect tcp/router:7447
      --zenoh-config /etc/pi-swarm/zenoh/agent.json5

  agent-uav-02:
    <<: *agent
    command: >-
      vehicle-agent --id uav-02 --backend sim --connect tcp/router:7447
      --zenoh-config /etc/pi-swarm/zenoh/agent.json5

  agent-uav-03:
    <<: *agent
    command: >-
      vehicle-agent --id uav-03 --backend sim --connect tcp/router:7447
      --zenoh-config /etc/pi-swarm/zenoh/agent.json5

  web:
    build: { context: ., args: { EXTRAS: web } }
    image: pi-swarm-web
    # web.json5 carries the UI's read-only ACL user; without credentials the
    # router refuses the session.
    command: >-
      python -m web --connect tcp/router:7447 --api http://groundstation:8000
      --zenoh-config /etc/pi-swarm/zenoh/web.json5
    depends_on: [router, groundstation]
    ports: ["8080:8080"]
    restart: unless-stopped
    volumes:
      - ./zenoh:/etc/pi-swarm/zenoh:ro
