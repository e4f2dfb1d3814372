// Feedback where the eye is: a form's errors get the focus (and are announced: role="alert"),
// and a slow action's form shows that it is busy and cannot be sent twice.
(function () {
  // a summary marked data-focus, else the first field a form put its error on
  const errors = document.querySelector("[data-focus]") || document.querySelector("ul.errorlist, .has-error");
  if (errors) {
    errors.scrollIntoView({ block: "center" });
    errors.focus({ preventScroll: true });
  }
  document.querySelectorAll("form[data-busy]").forEach((form) => {
    form.addEventListener("submit", (event) => {
      if (form.dataset.sent) {
        event.preventDefault(); // a second press while the first is on its way
        return;
      }
      form.dataset.sent = "1";
      form.setAttribute("aria-busy", "true");
      form.querySelectorAll("button[type=submit], button:not([type])").forEach((button) => {
        if (button === event.submitter || !event.submitter) {
          button.dataset.label = button.textContent;
          button.textContent = form.dataset.busy;
        }
        // disabled after the submission has taken the button's name and value
        setTimeout(() => { button.disabled = true; }, 0);
      });
    });
  });
  // a link to something slow (the draft certificate): say so while it is on its way
  document.querySelectorAll("a[data-busy]").forEach((link) => {
    link.addEventListener("click", () => {
      link.dataset.label = link.textContent;
      link.textContent = link.dataset.busy;
      link.setAttribute("aria-busy", "true");
    });
  });
  // back from the browser's cache (history): the form is usable again
  window.addEventListener("pageshow", (event) => {
    if (!event.persisted) return;
    document.querySelectorAll("a[data-busy][aria-busy]").forEach((link) => {
      link.removeAttribute("aria-busy");
      if (link.dataset.label) link.textContent = link.dataset.label;
    });
    document.querySelectorAll("form[data-busy][data-sent]").forEach((form) => {
      delete form.dataset.sent;
      form.removeAttribute("aria-busy");
      form.querySelectorAll("button").forEach((button) => {
        button.disabled = false;
        if (button.dataset.label) button.textContent = button.dataset.label;
      });
    });
  });
})();
