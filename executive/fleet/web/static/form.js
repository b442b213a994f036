// The transport form: submits a job through the API with the user's token.
(function () {
  const form = document.getElementById("transport");
  const token = document.getElementById("token");
  token.value = localStorage.getItem("ariadne-token") || "";
  form.addEventListener("submit", async (event) => {
    event.preventDefault();
    localStorage.setItem("ariadne-token", token.value);
    const from = document.getElementById("window_from").value;
    const until = document.getElementById("window_until").value;
    const body = {
      pickup: document.getElementById("pickup").value,
      delivery: document.getElementById("delivery").value,
      source: "web",
    };
    if (from || until) body.delivery_window = [from || "0:00", until || "24:00"];
    const result = document.getElementById("result");
    const response = await fetch("/api/jobs", {
      method: "POST",
      headers: {"Content-Type": "application/json",
                "Authorization": "Bearer " + token.value,
                "Idempotency-Key": crypto.randomUUID ? crypto.randomUUID() : String(Date.now())},
      body: JSON.stringify(body),
    });
    const data = await response.json();
    if (response.ok) {
      result.textContent = "Job " + data.id + " submitted (" + data.state + ")";
      result.dataset.job = data.id;
    } else {
      // a 422 lists its errors (a field's, or the server's about the whole request);
      // others carry one line
      const where = (e) => (e.loc || []).slice(1).join(".");
      const detail = Array.isArray(data.detail)
        ? data.detail.map((e) => (where(e) ? where(e) + ": " : "") + e.msg).join("; ")
        : data.detail;
      result.textContent = "Refused: " + (detail || response.status);
    }
  });
})();
