//! Who may talk to the viewer.
//!
//! On loopback (the default) anyone on this machine may, but only under a loopback host
//! name: a web page elsewhere that rebinds its own name to 127.0.0.1 (DNS rebinding) is
//! refused by the `Host` check, and its scripts by the WebSocket `Origin` check. With
//! `--host` set to another address the viewer is reachable from the network, and then a
//! random token, printed at start, must be in the page's and the socket's URL.

/// A random token: 128 bits as 32 hex digits.
pub fn random_token() -> Result<String, String> {
    let mut bytes = [0u8; 16];
    getrandom::fill(&mut bytes).map_err(|e| format!("no random numbers for the access token: {e}"))?;
    Ok(bytes.iter().map(|b| format!("{b:02x}")).collect())
}

/// The rules for one server.
#[derive(Clone, Debug)]
pub struct Access {
    /// Required in `?token=` when set.
    pub token: Option<String>,
    /// The port the server listens on (for the loopback `Host` check).
    pub port: u16,
}

impl Access {
    /// Whether a request with this `?token=`, `Host` and `Origin` may proceed.
    pub fn allows(
        &self,
        token: Option<&str>,
        host: Option<&str>,
        origin: Option<&str>,
    ) -> Result<(), &'static str> {
        match &self.token {
            Some(t) => {
                if !token.is_some_and(|given| same(given.as_bytes(), t.as_bytes())) {
                    return Err("missing or wrong token");
                }
            }
            None => {
                if !host.is_some_and(|h| self.loopback_host(h)) {
                    return Err("the Host header is not a loopback address of this server");
                }
            }
        }
        // Browsers always send Origin on WebSockets; it must be this server's page.
        if let (Some(o), Some(h)) = (origin, host)
            && o != format!("http://{h}")
        {
            return Err("the page's origin is not this server");
        }
        Ok(())
    }

    fn loopback_host(&self, host: &str) -> bool {
        let p = self.port;
        [format!("127.0.0.1:{p}"), format!("localhost:{p}"), format!("[::1]:{p}")].iter().any(|h| h == host)
    }
}

/// Equality in time independent of where the first difference is.
fn same(a: &[u8], b: &[u8]) -> bool {
    a.len() == b.len() && a.iter().zip(b).fold(0u8, |d, (x, y)| d | (x ^ y)) == 0
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn loopback_needs_a_loopback_host_and_a_matching_origin() {
        let a = Access { token: None, port: 8080 };
        assert!(a.allows(None, Some("127.0.0.1:8080"), None).is_ok());
        assert!(a.allows(None, Some("localhost:8080"), Some("http://localhost:8080")).is_ok());
        assert!(a.allows(None, Some("evil.example:8080"), None).is_err());
        assert!(a.allows(None, Some("127.0.0.1:9999"), None).is_err());
        assert!(a.allows(None, None, None).is_err());
        assert!(a.allows(None, Some("127.0.0.1:8080"), Some("http://evil.example")).is_err());
    }

    #[test]
    fn a_token_is_required_when_set() {
        let t = random_token().unwrap();
        assert_eq!(t.len(), 32);
        assert_ne!(t, random_token().unwrap());
        let a = Access { token: Some(t.clone()), port: 1 };
        assert!(a.allows(Some(&t), Some("10.0.0.5:1"), None).is_ok());
        assert!(a.allows(None, Some("10.0.0.5:1"), None).is_err());
        assert!(a.allows(Some("0123"), Some("10.0.0.5:1"), None).is_err());
        assert!(a.allows(Some(&t.replace(&t[..1], "x")), Some("10.0.0.5:1"), None).is_err());
    }
}
