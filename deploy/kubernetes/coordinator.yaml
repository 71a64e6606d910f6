# The coordinator: one pod (a StatefulSet of one, so at most one writer on the database), its
# database on a PersistentVolumeClaim, and the Service the workers and the dashboard use.
# The study's token must exist first as the Secret pulsefarm-token (see deploy/README.md):
#   kubectl create secret generic pulsefarm-token --from-literal=token="$(openssl rand -hex 32)"
apiVersion: v1
kind: Service
metadata:
  name: pulsefarm-coordinator
  labels:
    app.kubernetes.io/name: pulsefarm
    app.kubernetes.io/component: coordinator
spec:
  type: ClusterIP
  selector:
    app.kubernetes.io/name: pulsefarm
    app.kubernetes.io/component: coordinator
  ports:
    - name: http
      port: 8080
      targetPort: http
---
apiVersion: apps/v1
kind: StatefulSet
metadata:
  name: pulsefarm-coordinator
  labels:
    app.kubernetes.io/name: pulsefarm
    app.kubernetes.io/component: coordinator
spec:
  serviceName: pulsefarm-coordinator
  replicas: 1
  selector:
    matchLabels:
      app.kubernetes.io/name: pulsefarm
      app.kubernetes.io/component: coordinator
  template:
    metadata:
      labels:
        app.kubernetes.io/name: pulsefarm
        app.kubernetes.io/component: coordinator
    spec:
      terminationGracePeriodSeconds: 30
      securityContext:
        runAsNonRoot: true
        runAsUser: 10001
        runAsGroup: 10001
        fsGroup: 10001
        seccompProfile:
          type: RuntimeDefault
      initContainers:
        # The coordinator keeps its token next to the database (<db>.token, mode 0600). On the
        # first start it is the Secret's, so that the workers can read the same one; afterwards
        # the Secret and the stored token must agree.
        - name: install-token
          image: pulsefarm:latest
          command:
            - bash
            - -c
            - |
              set -euo pipefail
              secret=$(cat /run/secrets/pulsefarm/token)
              if [[ ! "$secret" =~ ^[0-9a-f]{32,}$ ]]; then
                echo "Secret pulsefarm-token: key token must be at least 32 lowercase hex digits (openssl rand -hex 32)" >&2
                exit 78
              fi
              stored=/var/lib/pulsefarm/farm.sqlite.token
              if [[ ! -s "$stored" ]]; then
                (umask 077 && printf '%s\n' "$secret" >"$stored")
              elif [[ "$(tr -d '[:space:]' <"$stored")" != "$secret" ]]; then
                echo "$stored differs from Secret pulsefarm-token: the workers would be refused" >&2
                exit 78
              fi
          securityContext:
            allowPrivilegeEscalation: false
            readOnlyRootFilesystem: true
            capabilities:
              drop: ["ALL"]
          volumeMounts:
            - name: data
              mountPath: /var/lib/pulsefarm
            - name: token
              mountPath: /run/secrets/pulsefarm
              readOnly: true
      containers:
        - name: coordinator
          image: pulsefarm:latest
          args:
            - coordinator
            - serve
            - --db
            - /var/lib/pulsefarm/farm.sqlite
            - --listen
            - 0.0.0.0:8080
            - --study
            - /etc/pulsefarm/study.toml
          ports:
            - name: http
              containerPort: 8080
          readinessProbe:
            httpGet:
              path: /readyz
              port: http
            periodSeconds: 5
          livenessProbe:
            httpGet:
              path: /healthz
              port: http
            initialDelaySeconds: 10
            periodSeconds: 10
            failureThreshold: 3
          resources:
            requests:
              cpu: "1"
              memory: 1Gi
            limits:
              cpu: "2"
              memory: 2Gi
          securityContext:
            allowPrivilegeEscalation: false
            readOnlyRootFilesystem: true
            capabilities:
              drop: ["ALL"]
          volumeMounts:
            - name: data
              mountPath: /var/lib/pulsefarm
            - name: study
              mountPath: /etc/pulsefarm
              readOnly: true
            - name: tmp
              mountPath: /tmp
      volumes:
        - name: token
          secret:
            secretName: pulsefarm-token
            defaultMode: 0440
        - name: study
          configMap:
            name: pulsefarm-study
        - name: tmp
          emptyDir: {}
  volumeClaimTemplates:
    # SQLite in WAL mode needs a local filesystem with shared memory: a block-storage class
    # (ReadWriteOnce), not NFS or another network filesystem.
    - metadata:
        name: data
        labels:
          app.kubernetes.io/name: pulsefarm
      spec:
        accessModes: ["ReadWriteOnce"]
        resources:
          requests:
            storage: 20Gi
