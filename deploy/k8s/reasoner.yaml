# reasoner: instruction -> object, part, grasp types (RAG store).
apiVersion: apps/v1
kind: Deployment
metadata:
  name: reasoner
  labels: {app.kubernetes.io/name: reasoner}
spec:
  replicas: 1
  selector:
    matchLabels: {app.kubernetes.io/name: reasoner}
  template:
    metadata:
      labels: {app.kubernetes.io/name: reasoner}
    spec:
      terminationGracePeriodSeconds: 15
      containers:
        - name: reasoner
          image: adavlg:dev
          imagePullPolicy: IfNotPresent
          command: ["python", "-m", "services.reasoner"]
          envFrom:
            - configMapRef: {name: adavlg-config}
          ports:
            - {name: grpc, containerPort: 50052}
            - {name: metrics, containerPort: 9092}
          # NOT_SERVING until models and tables are loaded: no traffic before that.
          startupProbe:
            grpc: {port: 50052, service: adavlg.v1.ReasonerService}
            periodSeconds: 5
            failureThreshold: 36
          readinessProbe:
            grpc: {port: 50052, service: adavlg.v1.ReasonerService}
            periodSeconds: 10
          livenessProbe:
            grpc: {port: 50052}
            periodSeconds: 20
          resources:
            requests: {cpu: "250m", memory: 768Mi}
            limits: {memory: 1536Mi}
          securityContext:
            allowPrivilegeEscalation: false
            capabilities: {drop: ["ALL"]}
          volumeMounts:
            - {name: knowledge, mountPath: /var/lib/adavlg}
      volumes:
        # Added knowledge survives container restarts, not rescheduling; use a
        # PersistentVolumeClaim to keep it (one reasoner replica writes it).
        - name: knowledge
          emptyDir: {sizeLimit: 256Mi}
---
apiVersion: v1
kind: Service
metadata:
  name: reasoner
  labels: {app.kubernetes.io/name: reasoner}
spec:
  selector: {app.kubernetes.io/name: reasoner}
  ports:
    - {name: grpc, port: 50052, targetPort: grpc}
    - {name: metrics, port: 9092, targetPort: metrics}
