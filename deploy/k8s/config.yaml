# Addresses and settings every adavlg container reads (services.runtime.config).
# perception and scorer run several replicas behind headless Services: "dns:///" makes the
# gateway's gRPC channels resolve every pod and spread calls over them (round_robin, set in
# services/gateway/backends.py); the servers close connections after
# ADAVLG_GRPC_MAX_CONNECTION_AGE_S so clients re-resolve and find pods added by a scale-up.
apiVersion: v1
kind: ConfigMap
metadata:
  name: adavlg-config
data:
  ADAVLG_BIND_HOST: "0.0.0.0"
  ADAVLG_LOG_LEVEL: INFO
  ADAVLG_GRPC_MAX_CONNECTION_AGE_S: "300"
  ADAVLG_PERCEPTION_ADDR: dns:///perception:50051
  ADAVLG_REASONER_ADDR: reasoner:50052
  ADAVLG_MAPPER_ADDR: mapper:50053
  ADAVLG_SCORER_ADDR: dns:///scorer:50054
  ADAVLG_TRACKER_ADDR: tracker:50055
  ADAVLG_GATEWAY_ADDR: gateway:50050
  ADAVLG_GATEWAY_URL: http://gateway:8080
