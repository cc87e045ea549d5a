# gateway: HTTP API (8080, /docs for OpenAPI) and GraspService (gRPC 50050); the only
# Service a robot talks to.
apiVersion: apps/v1
kind: Deployment
metadata:
  name: gateway
  labels: {app.kubernetes.io/name: gateway}
spec:
  # One replica: its plan history is a SQLite file (a volume per pod). More replicas work for
  # planning, but GET /v1/grasps/{id} then answers only for plans that pod made.
  replicas: 1
  strategy: {type: Recreate}
  selector:
    matchLabels: {app.kubernetes.io/name: gateway}
  template:
    metadata:
      labels: {app.kubernetes.io/name: gateway}
    spec:
      terminationGracePeriodSeconds: 15
      containers:
        - name: gateway
          image: adavlg:dev
          imagePullPolicy: IfNotPresent
          command: ["python", "-m", "services.gateway"]
          envFrom:
            - configMapRef: {name: adavlg-config}
          env:
            - {name: ADAVLG_GATEWAY_HISTORY, value: /var/lib/adavlg/plans.sqlite3}
          ports:
            - {name: http, containerPort: 8080}
            - {name: grpc, containerPort: 50050}
          startupProbe:
            httpGet: {path: /healthz, port: http}
            periodSeconds: 5
            failureThreshold: 24
          # 503 while any backend is not SERVING (the body names them).
          readinessProbe:
            httpGet: {path: /readyz, port: http}
            periodSeconds: 10
          livenessProbe:
            httpGet: {path: /healthz, port: http}
            periodSeconds: 20
          resources:
            requests: {cpu: 500m, memory: 512Mi}
            limits: {memory: 1Gi}
          securityContext:
            allowPrivilegeEscalation: false
            capabilities: {drop: ["ALL"]}
          volumeMounts:
            - {name: plan-history, mountPath: /var/lib/adavlg}
      volumes:
        # Plans survive container restarts, not rescheduling; use a PersistentVolumeClaim
        # to keep them longer.
        - name: plan-history
          emptyDir: {sizeLimit: 1Gi}
---
apiVersion: v1
kind: Service
metadata:
  name: gateway
  labels: {app.kubernetes.io/name: gateway}
spec:
  selector: {app.kubernetes.io/name: gateway}
  ports:
    - {name: http, port: 8080, targetPort: http}
    - {name: grpc, port: 50050, targetPort: grpc}
