// The invitation's code rides in the link's fragment (never sent to the server): put it in the form and
// take it out of the address bar, so that it is posted, not logged or kept in the history.
(function () {
  const code = decodeURIComponent(window.location.hash.slice(1));
  const field = document.getElementById("id_token");
  if (code && field) {
    field.value = code;
    history.replaceState(null, "", window.location.pathname);
  }
})();
