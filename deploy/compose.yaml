# smnet-server and a client on one DDS domain over the compose network. Build the image first:
#   docker build -f deploy/Dockerfile -t smnet .      (from the repository root)
#   docker compose -f deploy/compose.yaml up
# Each service names the other as its unicast discovery peer (Docker networks need not carry multicast).
services:
  server:
    image: smnet
    hostname: smnet-server
    environment:
      SMNET_DOMAIN: "0"
      SMNET_DDS_INTERFACE: eth0
      SMNET_DDS_PEERS: smnet-watch
    volumes:
      - smnet-data:/var/lib/smnet
    restart: unless-stopped
    stop_grace_period: 30s

  # A client that prints every change report of environment "home"; upload with
  #   docker compose -f deploy/compose.yaml run --rm watch upload home t1 /data/tour.drc
  watch:
    image: smnet
    hostname: smnet-watch
    depends_on: [server]
    environment:
      SMNET_DOMAIN: "0"
      SMNET_DDS_INTERFACE: eth0
      SMNET_DDS_PEERS: smnet-server
    entrypoint: ["/bin/sh", "-c", "dds_config.sh \"$$SMNET_DDS_INTERFACE\" \"$$SMNET_DDS_PEERS\" > /tmp/dds.xml && exec smnet \"$$@\" --domain \"$$SMNET_DOMAIN\" --config /tmp/dds.xml", "smnet"]
    command: ["watch", "home"]
    healthcheck:
      disable: true

volumes:
  smnet-data:
