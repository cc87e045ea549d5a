# mapper: grasp interface + hand -> collision-free hand grasps.
apiVersion: apps/v1
kind: Deployment
metadata:
  name: mapper
  labels: {app.kubernetes.io/name: mapper}
spec:
  replicas: 1
  selector:
    matchLabels: {app.kubernetes.io/name: mapper}
  template:
    metadata:
      labels: {app.kubernetes.io/name: mapper}
    spec:
      terminationGracePeriodSeconds: 15
      containers:
        - name: mapper
          image: adavlg:dev
          imagePullPolicy: IfNotPresent
          command: ["python", "-m", "services.mapper"]
          envFrom:
            - configMapRef: {name: adavlg-config}
          ports:
            - {name: grpc, containerPort: 50053}
            - {name: metrics, containerPort: 9093}
          # NOT_SERVING until models and tables are loaded: no traffic before that.
          startupProbe:
            grpc: {port: 50053, service: adavlg.v1.MapperService}
            periodSeconds: 5
            failureThreshold: 36
          readinessProbe:
            grpc: {port: 50053, service: adavlg.v1.MapperService}
            periodSeconds: 10
          livenessProbe:
            grpc: {port: 50053}
            periodSeconds: 20
          resources:
            requests: {cpu: "500m", memory: 1Gi}
            limits: {memory: 2Gi}
          securityContext:
            allowPrivilegeEscalation: false
            capabilities: {drop: ["ALL"]}
---
apiVersion: v1
kind: Service
metadata:
  name: mapper
  labels: {app.kubernetes.io/name: mapper}
spec:
  selector: {app.kubernetes.io/name: mapper}
  ports:
    - {name: grpc, port: 50053, targetPort: grpc}
    - {name: metrics, port: 9093, targetPort: metrics}
