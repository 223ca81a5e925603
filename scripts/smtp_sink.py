#!/usr/bin/env python3
"""A real SMTP server for the alert tests: aiosmtpd on 127.0.0.1, saving every accepted message.

For message N it writes DIR/N.json ({"mail_from", "rcpt_tos", "subject", "attachments": [file names], "content_types": [MIME types], "body": text}) and each
attachment's bytes as DIR/N.att<K>. Runs until killed.

Usage: python3 scripts/smtp_sink.py PORT DIR [CERT KEY starttls|implicit]   (needs: pip install aiosmtpd)
With CERT and KEY the server requires STARTTLS, or speaks TLS from the first byte (implicit).
"""
import email
import email.policy
import json
import os
import ssl
import sys
import time

from aiosmtpd.controller import Controller


class Saver:
    def __init__(self, out):
        self.out = out
        self.n = 0

    async def handle_DATA(self, server, session, envelope):
        self.n += 1
        msg = email.message_from_bytes(envelope.content, policy=email.policy.default)
        names, types = [], []
        body = msg.get_body(preferencelist=("plain",))
        for k, part in enumerate(msg.iter_attachments()):
            types.append(part.get_content_type())
            with open(os.path.join(self.out, f"{self.n}.att{k}"), "wb") as f:
                f.write(part.get_payload(decode=True))
            names.append(part.get_filename())
        record = {"mail_from": envelope.mail_from, "rcpt_tos": envelope.rcpt_tos, "subject": str(msg["subject"]), "attachments": names, "content_types": types,
                  "body": body.get_content() if body is not None else ""}
        tmp = os.path.join(self.out, f"{self.n}.json.tmp")
        with open(tmp, "w") as f:
            json.dump(record, f)
        os.rename(tmp, os.path.join(self.out, f"{self.n}.json"))
        return "250 OK"


def main():
    port, out = int(sys.argv[1]), sys.argv[2]
    os.makedirs(out, exist_ok=True)
    kwargs = {}
    if len(sys.argv) >= 6:
        ctx = ssl.create_default_context(ssl.Purpose.CLIENT_AUTH)
        ctx.load_cert_chain(sys.argv[3], sys.argv[4])
        if sys.argv[5] == "implicit":
            kwargs = {"ssl_context": ctx}
        else:
            kwargs = {"tls_context": ctx, "require_starttls": True}
    controller = Controller(Saver(out), hostname="127.0.0.1", port=port, **kwargs)
    controller.start()
    print("ready", flush=True)
    try:
        while True:
            time.sleep(3600)
    finally:
        controller.stop()


if __name__ == "__main__":
    main()
