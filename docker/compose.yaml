# COLMAS Studio behind an authenticating reverse proxy (Caddy, HTTP basic auth).
#   cp docker/colmas.env.example docker/colmas.env   # then set the user and the password hash
#   docker compose -f docker/compose.yaml up -d --build
# The editor (service colmas) is published nowhere: only the proxy reaches it, on the internal
# network. The proxy is published on the host's loopback by default (COLMAS_BIND to change it).
name: colmas

services:
  colmas:
    build:
      context: ..
      dockerfile: docker/Dockerfile
    image: colmas:latest
    command: ["colmas", "serve", "--host", "0.0.0.0", "--port", "8080"]
    expose:
      - "8080"
    volumes:
      - colmas-data:/data
    networks:
      - internal
    read_only: true
    tmpfs:
      - /tmp
    cap_drop:
      - ALL
    security_opt:
      - no-new-privileges:true
    restart: unless-stopped

  proxy:
    image: caddy:2
    env_file:
      - colmas.env
    environment:
      COLMAS_UPSTREAM: colmas:8080
    ports:
      - "${COLMAS_BIND:-127.0.0.1}:8080:8080"
    volumes:
      - ./Caddyfile:/etc/caddy/Caddyfile:ro
      - caddy-data:/data
    networks:
      - internal
      - public
    depends_on:
      colmas:
        condition: service_healthy
    cap_drop:
      - ALL
    cap_add:
      - NET_BIND_SERVICE
    security_opt:
      - no-new-privileges:true
    restart: unless-stopped

networks:
  internal:
    internal: true
  public: {}

volumes:
  colmas-data: {}
  caddy-data: {}
