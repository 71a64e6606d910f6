# The farm on one Docker host: one coordinator and N workers.
#   docker compose -f deploy/docker/compose.yaml up -d --build
#   docker compose -f deploy/docker/compose.yaml up -d --scale worker=8
# The dashboard is then at http://127.0.0.1:8080/ (published on the host's loopback only).
# The study is deploy/study.toml (or the file PULSEFARM_STUDY names).

services:
  coordinator:
    build:
      context: ../..
      dockerfile: deploy/docker/Dockerfile
    image: pulsefarm:latest
    command:
      - coordinator
      - serve
      - --db
      - /var/lib/pulsefarm/farm.sqlite
      - --listen
      - 0.0.0.0:8080
      - --study
      - /etc/pulsefarm/study.toml
    volumes:
      # The database and its token (farm.sqlite.token, mode 0600) on a named volume: a local disk
      # (SQLite's WAL needs shared memory, which network filesystems do not give).
      - farm-data:/var/lib/pulsefarm
      - ${PULSEFARM_STUDY:-../study.toml}:/etc/pulsefarm/study.toml:ro
    ports:
      - "127.0.0.1:8080:8080"
    healthcheck:
      test: ["CMD", "curl", "--fail", "--silent", "--max-time", "3", "http://127.0.0.1:8080/healthz"]
      interval: 10s
      timeout: 5s
      retries: 3
      start_period: 30s
    # Restart after a crash; compose cannot exclude the exits that would only repeat themselves
    # (2 bad command line, 3 database held by another coordinator, 1 conflicting study file), so
    # the retries are bounded.
    restart: on-failure:5
    stop_grace_period: 30s

  worker:
    image: pulsefarm:latest
    depends_on:
      coordinator:
        condition: service_healthy
    command: ["worker"]
    environment:
      PULSEFARM_URL: http://coordinator:8080
      # The coordinator's token, read from its volume (mounted read-only here).
      PULSEFARM_TOKEN_FILE: /run/pulsefarm/coordinator/farm.sqlite.token
      PULSEFARM_SLOTS: "${PULSEFARM_SLOTS:-2}"
    volumes:
      - farm-data:/run/pulsefarm/coordinator:ro
    deploy:
      replicas: ${PULSEFARM_WORKERS:-2}
      resources:
        limits:
          cpus: "${PULSEFARM_SLOTS:-2}"
    # 0: the study is done, stay down. 75 (coordinator unreachable) and crashes: start again.
    # Compose cannot exclude exit 78 (bad token/config), so the retries are bounded.
    restart: on-failure:5
    # After SIGTERM the worker releases unfinished simulations at once and gives finished results
    # 10 s to be acknowledged (PULSEFARM_DRAIN_GRACE_S); a minute leaves room.
    stop_grace_period: 60s
    stop_signal: SIGTERM

volumes:
  farm-data:
