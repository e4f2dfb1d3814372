from django.urls import path

from calibration import views

app_name = "calibration"

urlpatterns = [
    path("", views.dashboard, name="dashboard"),
    path("plates/<int:pk>/", views.plate_detail, name="plate"),
]
