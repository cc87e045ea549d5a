# tracker: object tracking, grasps moved with the object.
apiVersion: apps/v1
kind: Deployment
metadata:
  name: tracker
  labels: {app.kubernetes.io/name: tracker}
spec:
  replicas: 1
  selector:
    matchLabels: {app.kubernetes.io/name: tracker}
  template:
    metadata:
      labels: {app.kubernetes.io/name: tracker}
    spec:
      terminationGracePeriodSeconds: 15
      containers:
        - name: tracker
          image: adavlg:dev
          imagePullPolicy: IfNotPresent
          command: ["python", "-m", "services.tracker"]
          envFrom:
            - configMapRef: {name: adavlg-config}
          ports:
            - {name: grpc, containerPort: 50055}
            - {name: metrics, containerPort: 9095}
          # NOT_SERVING until models and tables are loaded: no traffic before that.
          startupProbe:
            grpc: {port: 50055, service: adavlg.v1.TrackerService}
            periodSeconds: 5
            failureThreshold: 36
          readinessProbe:
            grpc: {port: 50055, service: adavlg.v1.TrackerService}
            periodSeconds: 10
          livenessProbe:
            grpc: {port: 50055}
            periodSeconds: 20
          resources:
            requests: {cpu: "250m", memory: 512Mi}
            limits: {memory: 1Gi}
          securityContext:
            allowPrivilegeEscalation: false
            capabilities: {drop: ["ALL"]}
---
apiVersion: v1
kind: Service
metadata:
  name: tracker
  labels: {app.kubernetes.io/name: tracker}
spec:
  selector: {app.kubernetes.io/name: tracker}
  ports:
    - {name: grpc, port: 50055, targetPort: grpc}
    - {name: metrics, port: 9095, targetPort: metrics}
