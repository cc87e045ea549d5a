# perception: multi-view fusion, features, instances, scene CGRs. Several replicas: a scene
# one caches (scene_id) is unknown to the others, so Ground and tracking will need session
# affinity when they land; cluttered planning calls Perceive once and needs none.
apiVersion: apps/v1
kind: Deployment
metadata:
  name: perception
  labels: {app.kubernetes.io/name: perception}
spec:
  replicas: 2
  selector:
    matchLabels: {app.kubernetes.io/name: perception}
  template:
    metadata:
      labels: {app.kubernetes.io/name: perception}
    spec:
      terminationGracePeriodSeconds: 15
      containers:
        - name: perception
          image: adavlg:dev
          imagePullPolicy: IfNotPresent
          command: ["python", "-m", "services.perception"]
          envFrom:
            - configMapRef: {name: adavlg-config}
          ports:
            - {name: grpc, containerPort: 50051}
            - {name: metrics, containerPort: 9091}
          # NOT_SERVING until models and tables are loaded: no traffic before that.
          startupProbe:
            grpc: {port: 50051, service: adavlg.v1.PerceptionService}
            periodSeconds: 5
            failureThreshold: 36
          readinessProbe:
            grpc: {port: 50051, service: adavlg.v1.PerceptionService}
            periodSeconds: 10
          livenessProbe:
            grpc: {port: 50051}
            periodSeconds: 20
          resources:
            requests: {cpu: "1", memory: 2Gi}
            limits: {memory: 3Gi}
          securityContext:
            allowPrivilegeEscalation: false
            capabilities: {drop: ["ALL"]}
---
apiVersion: v1
kind: Service
metadata:
  name: perception
  labels: {app.kubernetes.io/name: perception}
spec:
  # Headless: one DNS record per pod, so the gateway balances calls itself.
  clusterIP: None
  selector: {app.kubernetes.io/name: perception}
  ports:
    - {name: grpc, port: 50051, targetPort: grpc}
    - {name: metrics, port: 9091, targetPort: metrics}
