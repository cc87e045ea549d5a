# scorer: hand-agnostic stability score beta.
apiVersion: apps/v1
kind: Deployment
metadata:
  name: scorer
  labels: {app.kubernetes.io/name: scorer}
spec:
  replicas: 2
  selector:
    matchLabels: {app.kubernetes.io/name: scorer}
  template:
    metadata:
      labels: {app.kubernetes.io/name: scorer}
    spec:
      terminationGracePeriodSeconds: 15
      containers:
        - name: scorer
          image: adavlg:dev
          imagePullPolicy: IfNotPresent
          command: ["python", "-m", "services.scorer"]
          envFrom:
            - configMapRef: {name: adavlg-config}
          ports:
            - {name: grpc, containerPort: 50054}
            - {name: metrics, containerPort: 9094}
          # NOT_SERVING until models and tables are loaded: no traffic before that.
          startupProbe:
            grpc: {port: 50054, service: adavlg.v1.ScorerService}
            periodSeconds: 5
            failureThreshold: 36
          readinessProbe:
            grpc: {port: 50054, service: adavlg.v1.ScorerService}
            periodSeconds: 10
          livenessProbe:
            grpc: {port: 50054}
            periodSeconds: 20
          resources:
            requests: {cpu: "1", memory: 1Gi}
            limits: {memory: 2Gi}
          securityContext:
            allowPrivilegeEscalation: false
            capabilities: {drop: ["ALL"]}
---
apiVersion: v1
kind: Service
metadata:
  name: scorer
  labels: {app.kubernetes.io/name: scorer}
spec:
  # Headless: one DNS record per pod, so the gateway balances calls itself.
  clusterIP: None
  selector: {app.kubernetes.io/name: scorer}
  ports:
    - {name: grpc, port: 50054, targetPort: grpc}
    - {name: metrics, port: 9094, targetPort: metrics}
